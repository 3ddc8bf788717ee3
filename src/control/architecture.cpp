#include "control/architecture.hpp"

#include <stdexcept>

// Every architecture lives in control/architectures/<name>.{hpp,cpp} and declares
//   std::unique_ptr<Architecture> make_<name>_architecture();
// A new one adds its header here and its entry to the table below (CMake compiles every
// .cpp there). The list is explicit, not __has_include: compiler caches don't notice a
// header that appears after a cached compile.
#include "control/architectures/csc_bilateral.hpp"
#include "control/architectures/sc_standard.hpp"
#include "control/architectures/sc_eso.hpp"
#include "control/architectures/sc_fuzzy_ndob.hpp"
#include "control/architectures/csc_nonlinear.hpp"
#include "control/architectures/csc_mdof.hpp"
#include "control/architectures/csc_dob.hpp"
#include "control/architectures/efc.hpp"
#include "control/architectures/efc_pd.hpp"
#include "control/architectures/rbfnn.hpp"
#include "control/architectures/csc_mmss.hpp"
#include "control/architectures/csc_multilateral.hpp"
#include "control/architectures/csc_multilateral_dob.hpp"
#include "control/architectures/sc_extended_dob.hpp"

namespace csc::control {

namespace {
struct Entry {
  const char* name;
  std::unique_ptr<Architecture> (*make)();
};

const std::vector<Entry>& entries() {
  static const std::vector<Entry> e = {
      {"csc_bilateral", make_csc_bilateral_architecture},
      {"sc_standard", make_sc_standard_architecture},
      {"sc_eso", make_sc_eso_architecture},
      {"sc_fuzzy_ndob", make_sc_fuzzy_ndob_architecture},
      {"csc_nonlinear", make_csc_nonlinear_architecture},
      {"csc_mdof", make_csc_mdof_architecture},
      {"csc_dob", make_csc_dob_architecture},
      {"efc", make_efc_architecture},
      {"efc_pd", make_efc_pd_architecture},
      {"rbfnn", make_rbfnn_architecture},
      {"csc_mmss", make_csc_mmss_architecture},
      {"csc_multilateral", make_csc_multilateral_architecture},
      {"csc_multilateral_dob", make_csc_multilateral_dob_architecture},
      {"sc_extended_dob", make_sc_extended_dob_architecture},
  };
  return e;
}
}  // namespace

std::unique_ptr<NodeLaw> Architecture::law_for_delay(const std::string& /*role*/, double /*T_s*/) const {
  throw std::logic_error("architecture " + name() + " cannot re-design its gains for a measured delay");
}

std::unique_ptr<Architecture> make_architecture(const std::string& name) {
  for (const auto& e : entries())
    if (name == e.name) return e.make();
  return nullptr;
}

std::vector<RoleTemplate> bilateral_roles(const std::vector<BilateralStream>& to_slave,
                                          const std::vector<BilateralStream>& to_master, int operator_width) {
  using K = seam::StreamKind;
  const int w = operator_width;
  RoleTemplate op{"operator",
                  {{"reflected_force", "csc_master_reflected_force", K::Force, "master", w, true}},
                  {{"operator_force", "csc_operator_force", K::Force, "", w, true}}};
  RoleTemplate master{"master", {{"operator_force", "csc_operator_force", K::Force, "operator", w, true}}, {}};
  RoleTemplate slave{"slave", {}, {}};
  for (const auto& s : to_slave) {
    master.outputs.push_back({s.name, s.topic, s.kind, "", s.width, true});
    slave.inputs.push_back({s.name, s.topic, s.kind, "master", s.width, true});
  }
  master.outputs.push_back({"reflected_force", "csc_master_reflected_force", K::Force, "", w, true});
  for (const auto& s : to_master) {
    master.inputs.push_back({s.name, s.topic, s.kind, "slave", s.width, true});
    slave.outputs.push_back({s.name, s.topic, s.kind, "", s.width, true});
  }
  return {op, master, slave};
}

std::vector<RoleTemplate> three_channel_roles(const std::string& topic_prefix, int width) {
  using K = seam::StreamKind;
  return bilateral_roles({{"master_composite", topic_prefix + "master_composite", K::Composite, width},
                          {"master_force", topic_prefix + "master_force", K::Force, width}},
                         {{"slave_composite", topic_prefix + "slave_composite", K::Composite, width}}, width);
}

LinkDelays bilateral_links(double T_s) {
  return {{"master_to_slave", T_s}, {"slave_to_master", T_s}, {"operator_to_master", 0.0}, {"master_to_operator", 0.0}};
}

std::vector<std::string> architecture_names() {
  std::vector<std::string> n;
  for (const auto& e : entries()) n.emplace_back(e.name);
  return n;
}

}  // namespace csc::control

#include "device/sims/constant_force_nd.hpp"

#include <limits>
#include <string>
#include <vector>

namespace csc::device {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

DeviceInfo nd_info(int dof) {
  DeviceInfo i;
  i.type = "constant_force_nd";
  i.dof = dof;
  i.unit = CommandUnit::Force_N;
  i.command_limit.fill(0.0);
  for (int j = 0; j < dof; ++j) i.command_limit[static_cast<std::size_t>(j)] = kConstantForceCommandLimit;
  i.has_force_sensor = true;
  i.has_button = false;
  i.position_unit = "m";
  return i;
}

ForceProfile read_profile(const config::Section& s) {
  const char* unit = "N (or N·m)";
  ForceProfile f;
  const std::string type = s.choice("type", {"constant", "step", "ramp"}, {"force profile of this joint"});
  if (type == "constant") {
    f.kind = ForceProfile::Kind::Constant;
    f.value = s.number("force_N", {unit, -kInf, kInf, false, "constant force"});
  } else if (type == "step") {
    f.kind = ForceProfile::Kind::Step;
    f.value = s.number_or("before_N", 0.0, {unit, -kInf, kInf, false, "force before the step"});
    f.value2 = s.number("after_N", {unit, -kInf, kInf, false, "force from the step on"});
    f.t1 = s.number("at_s", {"s", 0, kInf, false, "step time"});
  } else {
    f.kind = ForceProfile::Kind::Ramp;
    f.value = s.number_or("from_N", 0.0, {unit, -kInf, kInf, false, "force before the ramp"});
    f.value2 = s.number("to_N", {unit, -kInf, kInf, false, "force after the ramp"});
    f.t1 = s.number_or("start_s", 0.0, {"s", 0, kInf, false, "ramp start time"});
    f.duration = s.number("duration_s", {"s", 0, kInf, true, "ramp duration"});
  }
  return f;
}

}  // namespace

ConstantForceNdDevice::ConstantForceNdDevice(const std::array<ForceProfile, kMaxJoints>& profiles, int dof,
                                             std::int64_t step_ns)
    : SimulatedDevice(nd_info(dof), step_ns), profiles_(profiles), dof_(dof) {}

void ConstantForceNdDevice::reset_physics() { t_s_ = 0.0; }

void ConstantForceNdDevice::advance(double t_s, double h_s, const std::array<double, kMaxJoints>&) noexcept {
  t_s_ = t_s + h_s;
}

void ConstantForceNdDevice::measure(DeviceState& out) const noexcept {
  for (int j = 0; j < dof_; ++j) {
    const auto J = static_cast<std::size_t>(j);
    out.force[J] = profiles_[J].force(t_s_);
  }
}

std::unique_ptr<Device> make_constant_force_nd(const config::Section& cfg, const DeviceContext& ctx) {
  std::array<ForceProfile, kMaxJoints> prof{};
  int dof = 0;
  const bool has_const = cfg.has("force_N"), has_prof = cfg.has("profiles");
  if (has_const == has_prof)
    cfg.fail(has_prof ? "profiles" : "force_N",
             "give exactly one of force_N (a list of constant forces, one per joint) or profiles (a list of maps)");
  if (has_const) {
    const std::vector<double> f = cfg.numbers(
        "force_N", {"N (or N·m)", -kInf, kInf, false, "constant operator force per joint; the list length is the dof"}, 1,
        kMaxJoints);
    dof = static_cast<int>(f.size());
    for (std::size_t j = 0; j < f.size(); ++j) {
      prof[j].kind = ForceProfile::Kind::Constant;
      prof[j].value = f[j];
    }
  } else {
    const std::vector<config::Section> ps =
        cfg.sections("profiles", {"one force profile per joint (constant, step, ramp); the list length is the dof"});
    if (ps.empty() || ps.size() > static_cast<std::size_t>(kMaxJoints))
      cfg.fail("profiles", "expected 1 to " + std::to_string(kMaxJoints) + " profiles, got " + std::to_string(ps.size()));
    dof = static_cast<int>(ps.size());
    for (std::size_t j = 0; j < ps.size(); ++j) prof[j] = read_profile(ps[j]);
  }
  const std::int64_t step = read_step_ns(cfg, ctx);
  return std::make_unique<ConstantForceNdDevice>(prof, dof, step);
}

void register_constant_force_nd(DeviceRegistry& r) {
  r.add("constant_force_nd", make_constant_force_nd,
        "operator pushing each of n joints with its own force profile (force-sensor channel); records the commands");
}

}  // namespace csc::device

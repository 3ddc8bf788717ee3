#include "control/architecture_kit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "config/number_text.hpp"

namespace csc::control {

std::string one_based(int i) { return std::to_string(i + 1); }

std::string g6(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

int node_index(const std::string& name, const std::string& prefix, int count) {
  if (name.rfind(prefix, 0) != 0) return -1;
  const std::string rest = name.substr(prefix.size());
  if (rest.empty() || rest.size() > 2 || rest[0] == '0') return -1;
  for (char c : rest)
    if (c < '0' || c > '9') return -1;
  const int i = std::stoi(rest) - 1;
  return i >= 0 && i < count ? i : -1;
}

std::string given_gains_residual(const std::string& conditions, double largest, int digits) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, largest);
  return "given gains: largest " + conditions + " " + b;
}

std::string composite_root_label(double G2, double k_m, double k_s, double r_s) {
  char b[200];
  std::snprintf(b, sizeof b, "G2=%.6g k_m=%.6g k_s=%.6g r_s=%.6g: ", G2, k_m, k_s, r_s);
  return b;
}

std::string quantities_label(const std::vector<Quantity>& q) {
  std::string s;
  for (const auto& x : q) s += x.name + "=" + config::g17(x.value).substr(0, 10) + " ";
  return s + ": ";
}

const model::JointModel* bilateral_model(const std::string& role, const model::JointModel& master,
                                         const model::JointModel& slave) {
  if (role == "master") return &master;
  if (role == "slave") return &slave;
  return nullptr;
}

std::string rule_with_search(const std::string& rule, const std::string& search) {
  return rule + (search.empty() ? "" : " [" + search + "]");
}

BilateralDelays analysed_bilateral_delays(const LinkDelays& delays, DesignReport& r) {
  const BilateralDelays d{delays.at("master_to_slave"), delays.at("slave_to_master")};
  r.analysed_delays = {{"T_master_to_slave", d.T_ms, "s"}, {"T_slave_to_master", d.T_sm, "s"}};
  return d;
}

void warn_off_design_delay(const BilateralDelays& d, double T, DesignReport& r) {
  if (std::abs(d.T_ms - T) > 1e-12 || std::abs(d.T_sm - T) > 1e-12)
    r.warnings.push_back("the injected delays differ from the design delay T = " + config::g17(T) + " s");
}

void record_analysed_delays(const LinkDelays& delays, DesignReport& r) {
  for (const auto& [link, T] : delays) r.analysed_delays.push_back({"T_" + link, T, "s"});
}

double link_delay(const LinkDelays& delays, const std::string& link) {
  const auto it = delays.find(link);
  return it == delays.end() ? 0.0 : it->second;
}

std::vector<std::string> composite_master_columns() {
  return {"x_m1", "x_m2", "s_m", "s_s_delayed", "F_m", "F_r", "u_m"};
}

MultilateralNodes read_multilateral_nodes(const config::Section& d, const char* masters_doc, const char* slaves_doc,
                                          int max_k, int max_l) {
  MultilateralNodes n{d.sections("masters", {masters_doc}), d.sections("slaves", {slaves_doc})};
  const int k = n.k(), l = n.l();
  if (k < 1 || k > max_k)
    d.fail("masters", "expected 1 to " + std::to_string(max_k) + " masters (a slave node has 2k inputs, at most " +
                          std::to_string(kMaxPorts) + "), got " + std::to_string(k));
  if (l < 1 || l > max_l)
    d.fail("slaves", "expected 1 to " + std::to_string(max_l) + " slaves (a master node has 1 + l inputs, at most " +
                         std::to_string(kMaxPorts) + "), got " + std::to_string(l));
  return n;
}

std::vector<double> read_per_node(const config::Section& s, const std::string& key, std::size_t n,
                                  const config::NumberSpec& spec, std::optional<double> fallback) {
  // absent with a default: read through number_or, so the key is in the schema
  if (fallback && !s.has(key)) return std::vector<double>(n, s.number_or(key, *fallback, spec));
  std::vector<double> v = s.numbers(key, spec, 1, n, true);
  if (v.size() == 1 && n > 1) v.assign(n, v[0]);
  if (v.size() != n)
    s.fail(key, "expected " + std::to_string(n) + " numbers (or one for all), got " + std::to_string(v.size()));
  return v;
}

model::JointModel read_joint(const config::Section& s, const std::string& equation, const std::string& gain_doc) {
  const std::string row = "x2' = a1 x1 + a2 x2 + b u (" + equation + ")";
  const std::string gain = gain_doc.empty() ? "input gain, non-zero (" + equation + ")" : gain_doc;
  model::JointModel m;
  m.a1 = s.number("a1", {"1/s²", -1e6, 1e6, false, row.c_str()});
  m.a2 = s.number("a2", {"1/s", -1e6, 1e6, false, row.c_str()});
  m.b = s.number("b", {"(rad/s²)/input", -1e6, 1e6, false, gain.c_str()});
  if (m.b == 0.0) s.fail("b", "the input gain must not be 0");
  return m;
}

namespace {
model::JointModel read_analysis_joint(const config::Section& s, const char* gain_doc) {
  model::JointModel m;
  m.a1 = s.number_or("a1", 0.0, {"1/s²", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (analysis, plant: nominal)"});
  m.a2 = s.number("a2", {"1/s", -1e6, 1e6, false, "x2' = a1 x1 + a2 x2 + b u (analysis, plant: nominal)"});
  m.b = s.number("b", {"(rad/s²)/input", 0, 1e6, true, gain_doc});
  return m;
}
}  // namespace

AnalysisPlants read_analysis_plants(const config::Section& d, const char* gain_doc) {
  AnalysisPlants a;
  a.master = read_analysis_joint(d.section("master", {"master plant model x2' = a1 x1 + a2 x2 + b u"}), gain_doc);
  a.slave = read_analysis_joint(d.section("slave", {"slave plant model x2' = a1 x1 + a2 x2 + b (u − F_e)"}), gain_doc);
  const config::Section env = d.section("environment", {"environment F_e = k_e x + b_e ẋ (analysis only)"});
  a.k_e = env.number("k_e", {"N·m/rad", 0, 1e6, false, "environment stiffness"});
  a.b_e = env.number_or("b_e", 0.0, {"N·m·s/rad", 0, 1e6, false, "environment damping"});
  a.T = d.number("T_s", {"s", 0, 10, false, "design delay (default of the master–slave links)"});
  return a;
}

std::string canonical_numbers(std::initializer_list<double> v) {
  std::string c;
  for (double x : v) c += ":" + config::g17(x);
  return c;
}

std::string canonical_numbers(const AnalysisPlants& a) {
  return canonical_numbers(
      {a.master.a1, a.master.a2, a.master.b, a.slave.a1, a.slave.a2, a.slave.b, a.k_e, a.b_e, a.T});
}

void warn_authority_sums(const Eigen::MatrixXd& alpha, const std::string& tail, std::vector<std::string>& warnings) {
  for (Eigen::Index j = 0; j < alpha.rows(); ++j) {
    const double sum = alpha.row(j).sum();
    if (std::abs(sum - 1.0) > 1e-9)
      warnings.push_back("authority factors of slave " + one_based(static_cast<int>(j)) + " sum to " + g6(sum) + ", not 1" + tail);
  }
}

std::vector<RoleTemplate> multilateral_roles(const MultilateralStreams& s, int k, int l) {
  using K = seam::StreamKind;
  const std::string& pre = s.prefix;
  const std::string ms = "master_" + s.state, ss = "slave_" + s.state;
  std::vector<RoleTemplate> r;
  for (int j = 0; j < k; ++j) {
    RoleTemplate t;
    t.role = "operator";
    t.name = "operator" + one_based(j);
    t.inputs = {{"reflected_force", pre + "master_reflected_force", K::Force, "master" + one_based(j), 1, true}};
    t.outputs = {{"operator_force", pre + "operator_force", K::Force, "", 1, true}};
    r.push_back(t);
  }
  for (int j = 0; j < k; ++j) {
    RoleTemplate t;
    t.role = "master";
    t.name = "master" + one_based(j);
    t.inputs.push_back({"operator_force", pre + "operator_force", K::Force, "operator" + one_based(j), 1, true});
    for (int i = 0; i < l; ++i)
      t.inputs.push_back({"slave" + one_based(i) + "_" + s.state, pre + ss, K::Composite, "slave" + one_based(i), s.width, true});
    t.outputs = {{ms, pre + ms, K::Composite, "", s.width, true},
                 {"master_force", pre + "master_force", K::Force, "", 1, true},
                 {"reflected_force", pre + "master_reflected_force", K::Force, "", 1, true}};
    r.push_back(t);
  }
  for (int j = 0; j < l; ++j) {
    RoleTemplate t;
    t.role = "slave";
    t.name = "slave" + one_based(j);
    for (int i = 0; i < k; ++i) {
      const std::string m = "master" + one_based(i);
      t.inputs.push_back({m + "_" + s.state, pre + ms, K::Composite, m, s.width, true});
      t.inputs.push_back({m + "_force", pre + "master_force", K::Force, m, 1, true});
    }
    t.outputs = {{ss, pre + ss, K::Composite, "", s.width, true}};
    r.push_back(t);
  }
  return r;
}

namespace {
std::string master_to_slave(Eigen::Index i, Eigen::Index j) {
  return "master" + one_based(static_cast<int>(i)) + "_to_slave" + one_based(static_cast<int>(j));
}
std::string slave_to_master(Eigen::Index j, Eigen::Index i) {
  return "slave" + one_based(static_cast<int>(j)) + "_to_master" + one_based(static_cast<int>(i));
}
}  // namespace

LinkDelays multilateral_links(const Eigen::MatrixXd& T_s, const Eigen::MatrixXd& T_m) {
  LinkDelays d;
  const Eigen::Index k = T_m.rows(), l = T_s.rows();
  for (Eigen::Index j = 0; j < k; ++j) {
    d["operator" + one_based(static_cast<int>(j)) + "_to_master" + one_based(static_cast<int>(j))] = 0.0;
    d["master" + one_based(static_cast<int>(j)) + "_to_operator" + one_based(static_cast<int>(j))] = 0.0;
  }
  for (Eigen::Index j = 0; j < l; ++j)
    for (Eigen::Index i = 0; i < k; ++i) {
      d[master_to_slave(i, j)] = T_s(j, i);  // T_sj^i
      d[slave_to_master(j, i)] = T_m(i, j);  // T_mi^j
    }
  return d;
}

double largest_delay_deviation(const LinkDelays& delays, const Eigen::MatrixXd& T_s, const Eigen::MatrixXd& T_m) {
  double worst = 0;
  for (Eigen::Index j = 0; j < T_s.rows(); ++j)
    for (Eigen::Index i = 0; i < T_m.rows(); ++i) {
      worst = std::max(worst, std::abs(link_delay(delays, master_to_slave(i, j)) - T_s(j, i)));
      worst = std::max(worst, std::abs(link_delay(delays, slave_to_master(j, i)) - T_m(i, j)));
    }
  return worst;
}

void fail_unknown_node(const config::Section& node, const std::string& architecture, const std::string& role, int k,
                       int l) {
  node.fail_here(architecture + " has no node '" + role + "' (nodes: operator1.." + one_based(k - 1) + ", master1.." +
                 one_based(k - 1) + ", slave1.." + one_based(l - 1) + ")");
}

DelayedLoop::DelayedLoop(int n) : n_(n) { sys_.A0 = Eigen::MatrixXd::Zero(n, n); }

void DelayedLoop::add(double tau, int row, int col, double v) {
  if (tau <= 0.0) {
    sys_.A0(row, col) += v;
    return;
  }
  auto it = by_delay_.try_emplace(tau, Eigen::MatrixXd::Zero(n_, n_)).first;
  it->second(row, col) += v;
}

design::DelaySystem DelayedLoop::delay_system() const {
  design::DelaySystem s = sys_;
  for (const auto& [tau, M] : by_delay_) s.delayed.push_back({tau, M});
  return s;
}

}  // namespace csc::control

// csc-design: solves a trial's design conditions and prints the gains with the stability
// report (Taylor-model poles and the rightmost roots of the true delayed loop).
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli_common.hpp"
#include "runtime/link_budget.hpp"
#include "config/yaml_emit.hpp"

namespace {

std::string cx(std::complex<double> z) {
  char b[64];
  if (std::abs(z.imag()) < 1e-9 * std::max(1.0, std::abs(z.real())))
    std::snprintf(b, sizeof b, "%.6g", z.real());
  else
    std::snprintf(b, sizeof b, "%.6g%+.6gj", z.real(), z.imag());
  return b;
}

// The bandwidth budget's warnings: each site whose streams to the other sites need more than
// its uplink.
std::vector<std::string> budget_warnings(const csc::runtime::LinkBudget& b) {
  std::vector<std::string> w;
  char m[512];
  for (const auto& s : b.sites)
    if (s.over()) {
      std::snprintf(m, sizeof m,
                    "site %s sends %.0f kbit/s to the other sites, more than its uplink of %.0f kbit/s "
                    "(network.wan.uplink_kbit_s): its samples will queue and arrive late or not at all; lower "
                    "network.wan.send_rate_hz or trial.rate_hz",
                    s.host.c_str(), s.need_kbit_s, s.uplink_kbit_s);
      w.emplace_back(m);
    }
  return w;
}

void print_budget_text(const csc::runtime::LinkBudget& b) {
  if (b.links.empty()) return;
  std::printf("\nlinks (one sample on the wire: payload + RTPS + security + transport/IP headers):\n");
  for (const auto& l : b.links)
    std::printf("  %-8s -> %-8s %-18s %7.1f Hz x %4zu B (%zu + %zu + %zu + %zu) = %8.1f kbit/s\n", l.from.c_str(),
                l.to.c_str(), l.stream.c_str(), l.rate_hz, l.size.total(), l.size.payload, l.size.rtps, l.size.security,
                l.size.transport, l.kbit_s());
  for (const auto& s : b.sites) {
    std::printf("  site %s to the other sites: %.1f kbit/s", s.host.c_str(), s.need_kbit_s);
    if (s.uplink_kbit_s > 0) std::printf(" of an uplink of %.0f kbit/s%s", s.uplink_kbit_s, s.over() ? ": OVER" : "");
    std::printf("\n");
  }
  for (const auto& w : budget_warnings(b)) std::printf("warning: %s\n", w.c_str());
}

void print_text(const csc::runtime::Trial& t) {
  const auto& r = t.report;
  std::printf("%s — %s\ntrial %s, fingerprint %s\n\n", r.architecture.c_str(), r.theorem.c_str(), t.id.c_str(),
              csc::runtime::fingerprint_hex(t.fingerprint).c_str());
  std::printf("parameters:\n");
  for (const auto& q : r.parameters) std::printf("  %-10s = %-12.6g %s\n", q.name.c_str(), q.value, q.unit.c_str());
  std::printf("\ngains (%s):\n", r.choice_rule.c_str());
  for (const auto& q : r.gains) std::printf("  %-10s = %-12.6g %s\n", q.name.c_str(), q.value, q.unit.c_str());
  std::printf("\nregular solutions: %zu\n", r.solutions.size());
  for (std::size_t i = 0; i < r.solutions.size(); ++i) {
    std::printf("  [%zu]", i);
    for (const auto& q : r.solutions[i]) std::printf(" %s=%.6g", q.name.c_str(), q.value);
    std::printf("\n");
  }
  for (const auto& d : r.discarded) std::printf("  discarded: %s\n", d.c_str());
  std::printf("\nTaylor-model poles (x(t-T) ~ x - T x'):");
  for (const auto& p : r.taylor_poles) std::printf(" %s", cx(p).c_str());
  std::printf("  -> %s\n", r.taylor_verdict.c_str());
  std::printf("true delayed loop (");
  for (std::size_t i = 0; i < r.analysed_delays.size(); ++i)
    std::printf("%s%s = %g s", i ? ", " : "", r.analysed_delays[i].name.c_str(), r.analysed_delays[i].value);
  std::printf("), rightmost roots:");
  for (const auto& p : r.delayed_roots) std::printf(" %s", cx(p).c_str());
  std::printf("\n  -> %s (spectral abscissa %.6g 1/s)\n", r.delayed_verdict.c_str(), r.spectral_abscissa);
  if (!r.delay_margin_computed) std::printf("delay margin: not computed\n");
  else if (!r.delay_margin_complete)
    std::printf("delay margin: at least x%.4g (the search stopped at its work limit; larger factors not checked)\n",
                r.delay_margin_factor);
  else if (r.delay_margin_unbounded) std::printf("delay margin: unbounded (stable for every delay scaled up to x%g)\n", r.delay_margin_factor);
  else std::printf("delay margin: all delays may be scaled by x%.4g before a root reaches the imaginary axis\n", r.delay_margin_factor);
  std::printf("\npredicted steady state for a constant operator force (per N):\n");
  for (const auto& q : r.steady_state) std::printf("  %-26s = %.6g %s\n", q.name.c_str(), q.value, q.unit.c_str());
  for (const auto& w : r.warnings) std::printf("\nwarning: %s", w.c_str());
  if (!r.warnings.empty()) std::printf("\n");
}

void print_yaml(const csc::runtime::Trial& t, const csc::runtime::LinkBudget& b) {
  const auto& r = t.report;
  using csc::config::Text;
  YAML::Emitter e;
  csc::config::start_ascii_yaml(e);
  e.SetDoublePrecision(10);
  auto texts = [&](const char* key, const std::vector<std::string>& v) {
    e << YAML::Key << key << YAML::Value << YAML::BeginSeq;
    for (const auto& s : v) e << Text{s};
    e << YAML::EndSeq;
  };
  auto quantities = [&](const char* key, const std::vector<csc::control::Quantity>& v) {
    e << YAML::Key << key << YAML::Value << YAML::BeginMap;
    for (const auto& q : v) e << YAML::Key << q.name << YAML::Value << q.value;
    e << YAML::EndMap;
  };
  auto roots = [&](const char* key, const std::vector<std::complex<double>>& v) {
    e << YAML::Key << key << YAML::Value << YAML::BeginSeq;
    for (const auto& z : v) e << YAML::Flow << YAML::BeginSeq << z.real() << z.imag() << YAML::EndSeq;
    e << YAML::EndSeq;
  };
  e << YAML::BeginMap;
  e << YAML::Key << "trial" << YAML::Value << Text{t.id};
  e << YAML::Key << "architecture" << YAML::Value << Text{r.architecture};
  e << YAML::Key << "theorem" << YAML::Value << Text{r.theorem};
  e << YAML::Key << "fingerprint" << YAML::Value << Text{csc::runtime::fingerprint_hex(t.fingerprint)};
  quantities("parameters", r.parameters);
  quantities("gains", r.gains);
  e << YAML::Key << "choice_rule" << YAML::Value << Text{r.choice_rule};
  e << YAML::Key << "solutions" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : r.solutions) {
    e << YAML::Flow << YAML::BeginMap;
    for (const auto& q : s) e << YAML::Key << q.name << YAML::Value << q.value;
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  texts("discarded", r.discarded);
  roots("taylor_poles", r.taylor_poles);
  e << YAML::Key << "taylor_verdict" << YAML::Value << Text{r.taylor_verdict};
  quantities("analysed_delays", r.analysed_delays);
  roots("delayed_roots", r.delayed_roots);
  e << YAML::Key << "delayed_verdict" << YAML::Value << Text{r.delayed_verdict};
  e << YAML::Key << "spectral_abscissa" << YAML::Value << r.spectral_abscissa;
  e << YAML::Key << "delay_margin" << YAML::Value << YAML::BeginMap << YAML::Key << "unbounded" << YAML::Value
    << r.delay_margin_unbounded << YAML::Key << "factor" << YAML::Value << r.delay_margin_factor
    << YAML::Key << "complete" << YAML::Value << r.delay_margin_complete << YAML::EndMap;
  quantities("steady_state_per_newton", r.steady_state);
  std::vector<std::string> warnings = r.warnings;
  for (auto& w : budget_warnings(b)) warnings.push_back(std::move(w));
  texts("warnings", warnings);
  e << YAML::Key << "links" << YAML::Value << YAML::BeginSeq;
  for (const auto& l : b.links)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "from" << YAML::Value << Text{l.from} << YAML::Key << "to"
      << YAML::Value << Text{l.to} << YAML::Key << "stream" << YAML::Value << Text{l.stream} << YAML::Key << "rate_hz"
      << YAML::Value << l.rate_hz << YAML::Key << "wire_bytes" << YAML::Value << l.size.total() << YAML::Key
      << "kbit_s" << YAML::Value << l.kbit_s() << YAML::EndMap;
  e << YAML::EndSeq;
  e << YAML::Key << "sites" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : b.sites)
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "host" << YAML::Value << Text{s.host} << YAML::Key
      << "need_kbit_s" << YAML::Value << s.need_kbit_s << YAML::Key << "uplink_kbit_s" << YAML::Value
      << s.uplink_kbit_s << YAML::Key << "over" << YAML::Value << s.over() << YAML::EndMap;
  e << YAML::EndSeq;
  e << YAML::EndMap;
  std::cout << e.c_str() << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"csc-design: solve a trial's design conditions and print gains and stability"};
  csc::cli::TrialArgs args;
  csc::cli::add_trial_args(app, args);
  std::string format = "text";
  app.add_option("--format", format, "text or yaml")->check(CLI::IsMember({"text", "yaml"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : csc::runtime::kExitConfig;
  }
  csc::runtime::LoadOptions lo;
  lo.with_delay_margin = true;
  auto trial = csc::cli::load_or_report(args, lo);
  if (!trial) return csc::runtime::kExitConfig;
  const auto budget = csc::runtime::link_budget(*trial);
  if (format == "yaml") {
    print_yaml(*trial, budget);
  } else {
    print_text(*trial);
    print_budget_text(budget);
  }
  return 0;
}

#include "runtime/trial.hpp"

#include <arpa/inet.h>

#include <sys/stat.h>

#include "config/number_text.hpp"
#include "config/excerpt.hpp"

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>

#include "device/registry.hpp"

namespace csc::runtime {

std::uint64_t fnv1a64(const std::string& text) noexcept {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string fingerprint_hex(std::uint64_t fp) {
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(fp));
  return b;
}

std::int64_t Trial::loop_phase_ns(std::uint32_t index) const {
  if (!stagger_loops || nodes.empty()) return 0;
  return static_cast<std::int64_t>(index) * period_ns / static_cast<std::int64_t>(nodes.size());
}

const std::string& Trial::coordinator() const {
  for (const auto& n : nodes)
    if (n.name == "master") return n.name;
  return nodes.front().name;
}

TrialNode* Trial::node(const std::string& name) {
  return const_cast<TrialNode*>(static_cast<const Trial*>(this)->node(name));
}

const TrialNode* Trial::node(const std::string& name) const {
  for (const auto& n : nodes)
    if (n.name == name) return &n;
  return nullptr;
}

bool same_network_settings(const transport::NetworkSettings& a, const transport::NetworkSettings& b) {
  return a.backend == b.backend && a.domain == b.domain && a.partition == b.partition && a.interfaces == b.interfaces &&
         a.peers == b.peers && a.shared_memory == b.shared_memory && a.receive_buffer_bytes == b.receive_buffer_bytes &&
         a.security == b.security;
}

const ProcessGroup* Trial::process(const std::string& name) const {
  for (const auto& p : processes)
    if (p.name == name) return &p;
  return nullptr;
}

std::vector<std::string> Trial::hosts() const {
  std::vector<std::string> h;
  for (const auto& n : nodes)
    if (std::find(h.begin(), h.end(), n.host) == h.end()) h.push_back(n.host);
  return h;
}

namespace {

using config::g17;

void check_identifier(const config::Section& s, const std::string& key, const std::string& v) {
  // Quoted through excerpt(): a runaway quoted string may hold the rest of the file.
  if (v.empty() || v.size() > 48)
    s.fail(key, "expected 1 to 48 characters, got \"" + config::excerpt(v) + "\"" +
                    (v.size() > 60 ? "" : " (" + std::to_string(v.size()) + " bytes)"));
  for (char c : v)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
      s.fail(key, "expected letters, digits, '_' or '-', got \"" + config::excerpt(v) + "\"");
}

/// Default band of the delay check: the visible delay is the injected one plus the network and
/// up to a period of quantisation; a VM stall of a few ms passes, a standing queue does not.
constexpr std::int64_t kDefaultDelayBandNs = 10'000'000;

/// `safety.delay_guard`: absent, the design's delay assumption is checked with the default band
/// and a trip only warns (node log, status message, summary); `off` turns even that off; a map
/// sets the band and what a trip does (safe_state by default, or redesign, or warn).
void read_delay_guard(const config::Section& s, Trial& t) {
  if (const config::Value* v = s.raw("delay_guard"); v != nullptr && v->is_scalar()) {
    if (v->scalar != "off")
      throw config::ConfigError(v->mark, s.key_path("delay_guard"),
                                "expected a map {band_s, hold_s, action} or off, got \"" + config::excerpt(v->scalar) + "\"");
    s.document("delay_guard", {"map or off", "", "", "absent: band 10 ms, action warn",
                               "check of the design delay per input; off: no check"});
    t.safety.delay_band_ns = 0;
    t.safety.delay_warn_only = false;
    return;
  }
  auto g = s.optional_section("delay_guard", {"check of the design delay per input (absent: band 10 ms, warn; off: none)"});
  if (!g) return;
  t.safety.delay_band_ns = static_cast<std::int64_t>(std::llround(
      g->number("band_s", {"s", 0, 60, true, "allowed |measured one-way delay - design delay| per input"}) * 1e9));
  t.safety.delay_hold_ns = static_cast<std::int64_t>(std::llround(
      g->number_or("hold_s", 0.1, {"s", 0, 60, false, "outside the band this long: the guard trips"}) * 1e9));
  const std::string action = g->choice_or(
      "action", "safe_state", {"safe_state", "redesign", "warn"},
      {"what a trip does: safe_state (stay safe), redesign (every node ramps to zero, switches to gains designed for "
       "the measured delay at a common time and ramps back in) or warn (log and report, keep running)"});
  t.safety.redesign = action == "redesign";
  t.safety.delay_warn_only = action == "warn";
  t.safety.max_redesigns = static_cast<int>(
      g->integer_or("max_redesigns", 3, {"", 1, 100, false, "re-designs per run; a trip beyond them stays in the safe state"}));
  if (t.safety.redesign && !t.arch->supports_redesign())
    g->fail("action", "architecture " + t.arch->name() +
                          " cannot re-design its gains for a measured delay (csc_bilateral from design keys can); use "
                          "safe_state");
}

/// `monitor:` (the nodes' monitoring stream) and `dashboard:` (csc-launch's live page).
void read_monitoring(const config::Section& top, Trial& t) {
  double rate_hz = 50;
  if (auto m = top.optional_section("monitor", {"the nodes' decimated monitoring stream (live views)"}))
    rate_hz = m->number_or("rate_hz", 50,
                           {"Hz", 0, 1000, false,
                            "recording rows each node publishes per second for live views (0: none); rounded to "
                            "every N-th period"});
  const double period_s = static_cast<double>(t.period_ns) * 1e-9;
  t.monitor_every = rate_hz <= 0 ? 0 : std::max(1, static_cast<int>(std::lround(1.0 / (rate_hz * period_s))));
  auto d = top.optional_section("dashboard", {"csc-launch's live dashboard (also --dashboard [PORT])"});
  if (!d) return;
  DashboardSettings& b = t.dashboard;
  b.enabled = d->boolean_or("enabled", false, {"serve the dashboard without --dashboard"});
  b.port = static_cast<int>(d->integer_or("port", 8080, {"", 0, 65535, false, "TCP port of the page (0: any free one)"}));
  b.address_configured = d->has("address");
  b.address = d->text_or("address", "127.0.0.1",
                         {"IPv4 address the page listens on; another than 127.0.0.1 exposes the trial's signals "
                          "and its e-stop to that network (a warning is printed)"});
  in_addr a{};
  if (inet_pton(AF_INET, b.address.c_str(), &a) != 1)
    d->fail("address", "expected an IPv4 address such as 127.0.0.1, got \"" + config::excerpt(b.address) + "\"");
  b.remote_despite_security = d->boolean_or(
      "remote_despite_security", false,
      {"with DDS-Security on, a non-local address is refused unless this is true as well"});
  b.window_s = d->number_or("window_s", 10, {"s", 0.5, 600, false, "the page's scrolling window"});
  if (rate_hz <= 0 && b.enabled) d->fail("enabled", "the dashboard needs the monitoring stream: monitor.rate_hz is 0");
}

// `network:` at the top, and again under a node to override it for that node (a node on
// another host lists its own interfaces and peers; nodes of one trial may use different DDS
// implementations, which interoperate on the same topics). Unset keys keep `base`.
transport::NetworkSettings read_network(const config::Section& n, const transport::NetworkSettings& base) {
  transport::NetworkSettings ns = base;
  ns.backend = n.choice_or("backend", base.backend, {"fastdds", "cyclonedds", "inprocess"},
                           {"DDS implementation (fastdds, cyclonedds; inprocess: csc-sim only)"});
  ns.domain = static_cast<int>(n.integer_or("domain", base.domain, {"", 0, 232, false, "DDS domain id"}));
  ns.partition = n.text_or("partition", base.partition, {"DDS partition isolating this trial's traffic"});
  ns.interfaces = n.texts_or("interfaces", base.interfaces,
                             {"addresses DDS may use; default loopback only (discovery included)"});
  ns.peers = n.texts_or("peers", base.peers, {"unicast discovery peers (addresses); loopback is always a peer"});
  ns.shared_memory = n.boolean_or("shared_memory", base.shared_memory, {"Fast DDS shared-memory transport (same host only)"});
  const long rx_kb = n.integer_or(
      "receive_buffer_kb", static_cast<long>(base.receive_buffer_bytes / 1024),
      {"KiB", 0, 16384, false,
       "UDP receive buffer per socket (Fast DDS; 0: the system default; at least 64 when set): small, so a starved "
       "receiver drops stale samples instead of queueing them"});
  if (rx_kb > 0 && rx_kb < 64)
    n.fail("receive_buffer_kb", "expected 0 (the system default) or at least 64 (Fast DDS's largest message), got " +
                                    std::to_string(rx_kb));
  ns.receive_buffer_bytes = static_cast<std::uint32_t>(rx_kb) * 1024u;
  if (ns.interfaces.empty()) n.fail("interfaces", "expected at least one address");
  return ns;
}

// `network.security`: DDS-Security credentials, six file paths. Relative paths are relative to
// the trial file's directory (the credentials travel with the trial, wherever a node is started
// from); "{node}" stands for the participant's name (a node, or "launcher" for csc-launch), so
// one trial-level section names every node's own identity. A node's `network.security` overrides
// single keys. Paths stay templates here; resolve_security() substitutes and checks them.
struct SecurityKey {
  const char* key;
  std::string transport::SecuritySettings::*field;
  const char* doc;
};
const SecurityKey kSecurityKeys[] = {
    {"identity_ca", &transport::SecuritySettings::identity_ca, "DDS-Security: CA certificate of every identity (PEM)"},
    {"permissions_ca", &transport::SecuritySettings::permissions_ca,
     "DDS-Security: CA certificate that signed governance and permissions (PEM)"},
    {"governance", &transport::SecuritySettings::governance, "DDS-Security: signed governance document (S/MIME .p7s)"},
    {"certificate", &transport::SecuritySettings::certificate,
     "DDS-Security: the participant's identity certificate (PEM; {node}: the node's name)"},
    {"private_key", &transport::SecuritySettings::private_key, "DDS-Security: the participant's private key (PEM)"},
    {"permissions", &transport::SecuritySettings::permissions,
     "DDS-Security: the participant's signed permissions document (S/MIME .p7s)"},
};

/// Where each security path was written (for errors found once {node} is substituted).
struct SecuritySource {
  std::optional<config::Section> trial, node;  // sections that set keys (node wins)
};

void read_security(const config::Section& network, transport::SecuritySettings& sec, std::optional<config::Section>& from,
                   config::Schema& schema) {
  auto s = network.optional_section("security", {"DDS-Security credentials (absent: unsecured); scripts/security makes them"});
  if (!s) {
    // Still documented in the config reference (generated from the schema of the shipped
    // scenarios, which cannot carry credentials): all six are required in the section.
    for (const auto& k : kSecurityKeys)
      schema.record(network.key_path("security") + "." + k.key, {"path", "", "no control characters", "", k.doc});
    return;
  }
  for (const auto& k : kSecurityKeys) {
    sec.*k.field = s->path_or(k.key, sec.*k.field, {k.doc});
  }
  from = *s;
}

/// Substitutes {node} with `name`, makes relative paths relative to the trial file's directory
/// and checks every file is readable; `fail(key, problem)` (which throws) otherwise.
template <typename Fail>
void resolve_security_paths(transport::SecuritySettings& sec, const std::string& name, const std::string& trial_path,
                            Fail&& fail) {
  if (!sec.enabled()) return;
  const std::filesystem::path dir = std::filesystem::absolute(trial_path).parent_path();
  for (const auto& k : kSecurityKeys) {
    std::string& v = sec.*k.field;
    if (v.empty())
      fail(k.key, std::string("expected key '") + k.key + "' too: DDS-Security needs all of identity_ca, "
                  "permissions_ca, governance, certificate, private_key, permissions");
    for (std::size_t at; (at = v.find("{node}")) != std::string::npos;) v.replace(at, 6, name);
    std::filesystem::path p(v);
    if (p.is_relative()) p = dir / p;
    v = p.lexically_normal().string();
    std::FILE* f = std::fopen(v.c_str(), "rb");
    if (f == nullptr)
      fail(k.key, "cannot read " + v + " (for " + name + "): " + std::strerror(errno) +
                      " (scripts/security OUT_DIR NODE... makes the credentials)");
    std::fclose(f);
    // A key other users can read is no longer private (ssh refuses such keys too).
    struct stat st {};
    if (k.field == &transport::SecuritySettings::private_key && ::stat(v.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
      fail(k.key, v + " (for " + name + ") has mode " + mode + ": other users may read it; a private key must be " +
                      "its owner's only (chmod 600 it)");
    }
  }
}

/// resolve_security_paths with ConfigErrors at the key that named the file (a node's own
/// `network.security` key, else the trial's).
void resolve_security(transport::SecuritySettings& sec, const std::string& name, const std::string& trial_path,
                      const SecuritySource& src) {
  resolve_security_paths(sec, name, trial_path, [&](const char* key, const std::string& problem) {
    // At least one of them is set: security is enabled only by a key in one of them.
    const config::Section& where = (src.node && (src.node->has(key) || !src.trial)) ? *src.node : *src.trial;
    if (!where.has(key)) where.fail_here(problem);
    where.fail(key, problem);
  });
}


/// `loop_clock` and `servo_timeout_s` of node `n`: the device must have a servo loop running at
/// the trial's period, and the overrun policy must not replay ticks (the vendor ran them).
void read_loop_clock(const config::Section& ns, TrialNode& n, const Trial& t) {
  const std::string clock = ns.choice_or(
      "loop_clock", "timer", {"timer", "device"},
      {"what paces the loop: timer (the node's clock_nanosleep) or device (the device's own servo loop: an "
       "OpenHaptics scheduler callback, a HIL task; offline csc-sim ignores it)"});
  n.servo_clock = clock == "device";
  const double timeout_s = ns.number_or(
      "servo_timeout_s", 0.05,
      {"s", 0, 10, true, "with loop_clock device: no servo tick for this long stops the node (safe state)"});
  n.servo_timeout_ns = static_cast<std::int64_t>(std::llround(timeout_s * 1e9));
  if (!n.servo_clock) return;
  const std::int64_t servo = n.device->servo_period_ns();
  if (servo <= 0)
    ns.fail("loop_clock", "the device (type " + n.device->info().type +
                              ") has no servo loop of its own to pace the node; use loop_clock: timer");
  if (servo != t.period_ns)
    ns.fail("loop_clock", "the device's servo loop runs every " + std::to_string(servo) + " ns, the trial's period is " +
                              std::to_string(t.period_ns) + " ns");
  if (t.overrun == OverrunPolicy::CatchUp)
    ns.fail("loop_clock", "runtime.overrun_policy catch_up cannot replay the device's servo ticks; use skip or stop");
  if (n.servo_timeout_ns <= t.period_ns)
    ns.fail("servo_timeout_s", "must exceed the period (" + g17(static_cast<double>(t.period_ns) * 1e-9) + " s)");
}

/// Puts `n` into its process group: the one its `process:` key names (checked to agree on
/// host and network), else one per node, or per host and network settings with
/// runtime.processes: per_host.
void assign_process(Trial& t, TrialNode& n, const config::Section& ns, bool per_host) {
  const bool named = !n.process.empty();
  if (!named && !per_host) n.process = n.name;
  if (!named && per_host) {
    // The first group of this host whose nodes have the same network settings, else a new one.
    for (const auto& g : t.processes)
      if (g.host == n.host && g.name.rfind("host-", 0) == 0 && same_network_settings(t.node(g.nodes.front())->network, n.network)) {
        n.process = g.name;
        break;
      }
    if (n.process.empty()) {
      const std::string base = "host-" + (n.host.empty() ? std::string("local") : n.host);
      n.process = base;
      for (int k = 2; t.process(n.process); ++k) n.process = base + "-" + std::to_string(k);
    }
  }
  for (auto& g : t.processes) {
    if (g.name != n.process) continue;
    const TrialNode* first = t.node(g.nodes.front());
    if (g.host != n.host)
      ns.fail(named ? "process" : "host", "expected the host of the other nodes of process '" + g.name + "' (\"" + g.host +
                                              "\", node " + g.nodes.front() + "), got \"" + n.host + "\"");
    if (first && !same_network_settings(first->network, n.network))
      ns.fail(named ? "process" : "network",
              "nodes of one process share one DDS participant: expected the network settings of node " + g.nodes.front() +
                  " (process '" + g.name + "')" +
                  (first->network.security == n.network.security
                       ? std::string()
                       : std::string("; their network.security credentials differ (a per-node identity, e.g. {node} in "
                                     "the paths, needs one process per node)")));
    g.nodes.push_back(n.name);
    return;
  }
  t.processes.push_back(ProcessGroup{n.process, n.host, {n.name}});
}

}  // namespace

transport::NetworkSettings Trial::network_for(const std::string& participant) const {
  transport::NetworkSettings n = network;
  resolve_security_paths(n.security, participant, path, [&](const char* key, const std::string& problem) {
    throw std::invalid_argument(path + ": network.security." + key + ": " + problem);
  });
  return n;
}

std::unique_ptr<Trial> load_trial(const std::string& path, const std::vector<std::string>& overrides,
                                  const LoadOptions& options) {
  auto t = std::make_unique<Trial>();
  t->path = path;
  config::Value root = config::parse_file(path);
  for (const auto& o : overrides) config::apply_override(root, o);
  if (!root.is_map()) throw config::ConfigError(root.mark, "", std::string("expected a map at the top, got ") + root.kind_name());
  const config::Section top(root, "", &t->schema);

  // trial:
  const config::Section tr = top.section("trial", {"what the trial is"});
  t->id = tr.text("id", {"trial name: letters, digits, '_' or '-'"});
  check_identifier(tr, "id", t->id);
  const std::string arch_name = tr.choice("architecture", control::architecture_names(), {"control architecture"});
  t->duration_s = tr.number("duration_s", {"s", 0, 86400, false, "run length; 0 runs until stopped"});
  const double rate = tr.number_or("rate_hz", 1000, {"Hz", 10, 20000, false, "control loop rate of every node"});
  t->period_ns = static_cast<std::int64_t>(1e9 / rate + 0.5);
  if (std::abs(1e9 / static_cast<double>(t->period_ns) - rate) > 1e-6 * rate)
    tr.fail("rate_hz", "expected a rate whose period is a whole number of nanoseconds");

  // design:
  t->arch = control::make_architecture(arch_name);
  const config::Section design = top.section("design", {"design parameters of the architecture"});
  t->arch->read(design);
  try {
    t->arch->solve();
  } catch (const config::ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    throw config::ConfigError(design.mark(), "design", std::string("no usable design: ") + e.what());
  }

  // links: the injected delays (receiver side); defaults come from the design.
  const control::LinkDelays defaults = t->arch->default_links();
  t->design_delays = defaults;
  const auto links = top.optional_section("links", {"injected delay per directed link"});
  for (const auto& [name, T] : defaults) {
    transport::DelayProfile p;
    p.T_s = T;
    if (links) {
      if (auto l = links->optional_section(name, {"one directed link"})) {
        if (auto d = l->optional_section("delay", {"injected delay of this link (see delay_profile.hpp)"}))
          p = transport::read_delay_profile(*d);
      }
    }
    t->links[name] = p;
    t->analysed_delays[name] =
        p.base == transport::DelayProfile::Base::Constant && p.jitter == transport::DelayProfile::Jitter::None
            ? p.T_s
            : p.max_delay_s();
  }
  t->report = t->arch->analyse(t->analysed_delays, options.with_delay_margin);
  for (const auto& [name, p] : t->links)
    if (p.base != transport::DelayProfile::Base::Constant || p.jitter != transport::DelayProfile::Jitter::None)
      t->report.warnings.push_back("link " + name + " has a time-varying delay (" + p.describe() +
                                   "); the stability report uses its maximum");

  // safety: (the delay assumption is checked by default: a warning, see read_delay_guard)
  t->safety.delay_band_ns = kDefaultDelayBandNs;
  t->safety.delay_warn_only = true;
  t->safety.max_latency_ns = 50'000'000;
  if (auto s = top.optional_section("safety", {"safe-state settings"})) {
    t->safety.peer_timeout_ns = static_cast<std::int64_t>(
        s->number_or("peer_timeout_s", 0.1, {"s", 0.002, 10, false, "no arrival from a peer for this long: safe state"}) * 1e9);
    t->safety.ramp_down_ns = static_cast<std::int64_t>(
        s->number_or("ramp_down_s", 0.2, {"s", 0, 10, false, "command ramp to zero in the safe state"}) * 1e9);
    t->safety.reengage = s->boolean_or(
        "reengage", true, {"re-engage a lost peer whose samples come back (e.g. a restarted node); false: stay safe"});
    t->safety.reengage_hold_ns = static_cast<std::int64_t>(
        s->number_or("reengage_hold_s", 0.25,
                     {"s", 0, 10, false, "a returned peer's samples must arrive steadily this long before re-engaging"}) *
        1e9);
    t->safety.reengage_ramp_ns = static_cast<std::int64_t>(
        s->number_or("reengage_ramp_s", 1.0,
                     {"s", 0, 60, false, "safety gain ramp 0 -> 1 on re-engagement or join (0: switch, not bumpless)"}) *
        1e9);
    t->allow_unstable = s->boolean_or("allow_unstable_design", false,
                                      {"run a design whose true delayed loop is unstable (simulation studies)"});
    t->safety.max_latency_ns = static_cast<std::int64_t>(std::llround(
        s->number_or("max_latency_s", 0.05,
                     {"s", 0, 10, false,
                      "a received sample older than this on arrival (transit, not the injected delay) is discarded and "
                      "counted: a starved receiver never shows the law stale data late (0: off)"}) *
        1e9));
    read_delay_guard(*s, *t);
  }
  // The true delayed loop is what the hardware sees: unstable there, the trial is refused
  // whatever the Taylor model says (stable Taylor model: the design assumption is wrong;
  // unstable Taylor model too: the design itself is).
  if ((t->report.truly_unstable || t->report.delayed_verdict == "unstable") && !t->allow_unstable)
    throw config::ConfigError(
        design.mark(), "design",
        std::string(t->report.truly_unstable ? "the Taylor model is stable but the true delayed loop is unstable"
                                             : "the true delayed loop is unstable (Taylor model: " +
                                                   (t->report.taylor_verdict.empty() ? std::string("not analysed")
                                                                                     : t->report.taylor_verdict) +
                                                   ")") +
            " at the configured delays (spectral abscissa " + g17(t->report.spectral_abscissa) +
            " 1/s); set safety.allow_unstable_design: true to run it anyway");

  // network:, runtime:, output:
  SecuritySource security_source;
  {
    transport::NetworkSettings base;  // NetworkSettings' defaults: Fast DDS, domain 0, loopback only
    base.partition = "csc-" + t->id;
    base.receive_buffer_bytes = 64 * 1024;  // a few hundred stream samples, not 200 ms of them
    if (auto n = top.optional_section("network", {"DDS settings of every node"})) {
      t->network = read_network(*n, base);
      read_security(*n, t->network.security, security_source.trial, t->schema);
    } else {
      t->network = base;
    }
  }
  bool processes_per_host = false;
  if (auto r = top.optional_section("runtime", {"real-time settings of the node loops"})) {
    t->realtime.lock_memory = r->boolean_or("lock_memory", true, {"mlockall the node processes"});
    t->realtime.sched_fifo = r->boolean_or("sched_fifo", true, {"SCHED_FIFO loop threads (fallback with a warning)"});
    t->realtime.priority = static_cast<int>(r->integer_or("priority", 80, {"", 1, 99, false, "SCHED_FIFO priority"}));
    t->realtime.cpu = static_cast<int>(r->integer_or("cpu", -1, {"", -1, 1023, false, "pin loop threads to this CPU"}));
    t->realtime.sender_priority = static_cast<int>(r->integer_or(
        "sender_priority", 0,
        {"", 0, 99, false, "SCHED_FIFO priority of the DDS sender thread (0: SCHED_OTHER); for processes of several nodes"}));
    const std::string pol = r->choice_or("overrun_policy", "skip", {"skip", "catch_up", "stop"},
                                         {"what an overrun does to the missed deadlines"});
    t->overrun = pol == "skip" ? OverrunPolicy::Skip : pol == "catch_up" ? OverrunPolicy::CatchUp : OverrunPolicy::Stop;
    t->max_consecutive_overruns = static_cast<std::uint64_t>(r->integer_or(
        "max_consecutive_overruns", 50,
        {"", 0, 1000000, false,
         "loop watchdog: stop the node safely (device zeroed, exit 5) after this many overruns in a row, whatever "
         "overrun_policy says; 50 at 1 kHz is a loop late for 50 ms, half a peer timeout of 0.1 s; 0: never"}));
    t->stagger_loops = r->boolean_or("stagger_loops", true,
                                     {"offset node i's deadlines by i·period/nodes so co-located loops do not collide"});
    t->start_delay_s = r->number_or("start_delay_s", 0.5, {"s", 0.15, 10, false, "start lead after the start command"});
    t->ready_timeout_s = r->number_or("ready_timeout_s", 20, {"s", 1, 600, false, "wait for peers at most this long"});
    processes_per_host =
        r->choice_or("processes", "per_node", {"per_node", "per_host"},
                     {"csc-launch: one process per node, or one per host for the nodes with equal network settings "
                      "(they share a DDS participant); a node's `process:` key overrides"}) == "per_host";
  }
  t->output_dir = "runs/" + t->id;
  if (auto o = top.optional_section("output", {"where recordings go"})) {
    t->output_dir = o->path_or("dir", "runs/" + t->id, {"directory of recordings and summaries"});
    t->record_every = static_cast<std::uint32_t>(o->integer_or(
        "record_every", 1,
        {"periods", 1, 1e6, false,
         "a recorded row every this many periods from the start (csc-sim and the nodes; 1: every period)"}));
  }
  read_monitoring(top, *t);

  // nodes:
  const config::Section nodes = top.section("nodes", {"one map per role"});
  const auto roles = t->arch->roles();
  std::uint32_t index = 0;
  for (const auto& r : roles) {
    const config::Section ns = nodes.section(r.node(), {"a node of the trial"});
    TrialNode n;
    n.name = r.node();
    n.role = r.role;
    device::DeviceContext ctx;
    ctx.role = r.role;
    ctx.period_ns = t->period_ns;
    ctx.nominal = t->arch->nominal_model(r.node());
    n.device = device::DeviceRegistry::global().create(ns.section("device", {"the node's device (registry type)"}), ctx);
    n.law = t->arch->make_law(r.node(), ns);
    n.law->check_device(n.device->info(), ns);
    SecuritySource node_security{security_source.trial, std::nullopt};
    if (auto nn = ns.optional_section("network", {"this node's DDS settings (override the trial's network:)"})) {
      n.network = read_network(*nn, t->network);
      read_security(*nn, n.network.security, node_security.node, t->schema);
    } else {
      n.network = t->network;
    }
    resolve_security(n.network.security, n.name, t->path, node_security);
    n.host = ns.text_or("host", "", {"machine this node runs on (csc-launch --host starts only that host's nodes)"});
    if (!n.host.empty()) check_identifier(ns, "host", n.host);
    n.process = ns.text_or("process", "", {"process to run in with the other nodes naming it (one DDS participant)"});
    if (!n.process.empty()) check_identifier(ns, "process", n.process);
    assign_process(*t, n, ns, processes_per_host);
    if (auto b = ns.optional_section("inject_busy", {"fault injection: extra computation in every tick of a time window"})) {
      n.inject_busy.from_s = b->number_or("from_s", 0, {"s", 0, 1e6, false, "start of the window, trial time"});
      n.inject_busy.for_s = b->number_or("for_s", 1e6, {"s", 0, 1e6, false, "length of the window"});
      n.inject_busy.extra_ns = static_cast<std::int64_t>(
          b->number("extra_us", {"us", 0, 1e6, false, "busy-wait added after each tick (≥ the period: every tick overruns)"}) *
          1e3);
    }
    read_loop_clock(ns, n, *t);
    if (auto l = ns.optional_section("limits", {"motion limits of the node's device (every joint): safe state beyond them"})) {
      MotionLimits& ml = n.spec.motion_limits;
      ml.velocity = l->number_or("velocity", 0, {"rad/s or m/s", 0, 1e6, false, "|velocity| limit (0: none)"});
      ml.position_min = l->number_or("position_min", -1e300, {"rad or m", -1e300, 1e300, false, "lowest position"});
      ml.position_max = l->number_or("position_max", 1e300, {"rad or m", -1e300, 1e300, false, "highest position"});
      // The key absent: no limit on that side (MotionLimits uses infinities for that).
      if (!l->has("position_min")) ml.position_min = -std::numeric_limits<double>::infinity();
      if (!l->has("position_max")) ml.position_max = std::numeric_limits<double>::infinity();
      if (ml.position_min >= ml.position_max)
        l->fail("position_max", "must be above position_min (" + g17(ml.position_min) + ")");
    }
    if (auto f = ns.optional_section("inject_faults", {"fault injection: corrupted, reordered and duplicated samples sent by this node"})) {
      SendFaults& sf = n.spec.send_faults;
      sf.from_s = f->number_or("from_s", 0, {"s", 0, 1e6, false, "start of the window, trial time"});
      sf.for_s = f->number_or("for_s", 1e6, {"s", 0, 1e6, false, "length of the window"});
      sf.nonfinite = f->number_or("nonfinite", 0, {"", 0, 1, false, "probability that a sent sample carries NaN"});
      sf.reorder = f->number_or("reorder", 0, {"", 0, 1, false, "probability that a sample is sent after the next one"});
      sf.duplicate = f->number_or("duplicate", 0, {"", 0, 1, false, "probability that a sample is sent twice"});
      sf.seed = static_cast<std::uint64_t>(f->integer_or("seed", 1, {"", 0, 9007199254740992.0, false, "seed of the draws"}));
      if (sf.nonfinite + sf.reorder + sf.duplicate >= 1.0)
        throw config::ConfigError(f->mark(), f->path(), "nonfinite + reorder + duplicate must be < 1 (one draw per sample selects at most one fault), got " +
                                                  std::to_string(sf.nonfinite + sf.reorder + sf.duplicate));
    }
    n.spec.name = n.name;
    n.spec.role = r.role;
    n.spec.index = index++;
    n.spec.period_ns = t->period_ns;
    n.spec.record_every = t->record_every;
    n.spec.safety = t->safety;
    for (const auto& ip : r.inputs) {
      InputPortSpec in;
      in.name = ip.name;
      in.topic = ip.topic;
      in.kind = ip.kind;
      in.peer = ip.peer;
      in.width = ip.width;
      in.watchdog = ip.watchdog;
      const std::string link = ip.peer + "_to_" + r.node();
      auto it = t->links.find(link);
      if (it == t->links.end()) throw std::logic_error("architecture " + arch_name + " has no link " + link);
      in.delay = it->second;
      in.design_delay_ns = static_cast<std::int64_t>(std::llround(t->design_delays.at(link) * 1e9));
      const auto rl = t->arch->redesign_links();
      in.redesigned_link = std::find(rl.begin(), rl.end(), link) != rl.end();
      n.spec.inputs.push_back(in);
    }
    for (const auto& op : r.outputs) {
      OutputPortSpec out;
      out.name = op.name;
      out.topic = op.topic;
      out.kind = op.kind;
      out.width = op.width;
      // Echo the stamps of the node that consumes this stream (round-trip time): a consumer of
      // this node's instance of the (keyed, shared) topic.
      for (const auto& c : roles)
        for (const auto& cin : c.inputs)
          if (cin.topic == op.topic && cin.peer == r.node() && out.echo_input < 0)
            for (std::size_t k = 0; k < r.inputs.size(); ++k)
              if (r.inputs[k].peer == c.node()) {
                out.echo_input = static_cast<int>(k);
                break;
              }
      n.spec.outputs.push_back(out);
    }
    t->nodes.push_back(std::move(n));
  }

  config::check_unknown_keys(root);

  // Fingerprint: control parameters and gains, rate, injected delays, safety — not hosts,
  // paths or real-time settings, which may differ between machines.
  std::string c = "arch=" + t->arch->canonical() + ";period_ns=" + std::to_string(t->period_ns);
  for (const auto& [name, p] : t->links) c += ";link." + name + "=" + p.canonical();
  c += ";peer_timeout_ns=" + std::to_string(t->safety.peer_timeout_ns) +
       ";ramp_down_ns=" + std::to_string(t->safety.ramp_down_ns) + ";reengage=" + (t->safety.reengage ? "1" : "0") +
       ";reengage_hold_ns=" + std::to_string(t->safety.reengage_hold_ns) +
       ";reengage_ramp_ns=" + std::to_string(t->safety.reengage_ramp_ns) +
       ";delay_band_ns=" + std::to_string(t->safety.delay_band_ns) + ";delay_hold_ns=" + std::to_string(t->safety.delay_hold_ns) +
       (t->safety.delay_warn_only ? ";delay_warn" : "") + ";max_latency_ns=" + std::to_string(t->safety.max_latency_ns) +
       (t->safety.redesign ? ";delay_redesign=" + std::to_string(t->safety.max_redesigns) : std::string()) +
       ";trial=" + t->id;
  t->canonical = c;
  t->fingerprint = fnv1a64(c);
  for (auto& n : t->nodes) n.spec.fingerprint = t->fingerprint;
  return t;
}

}  // namespace csc::runtime

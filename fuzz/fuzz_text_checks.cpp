// csc-teleop fuzz target: the checks of text that arrives from the network
// (transport/text_checks: sanitize_text, sanitize(NodeStatus), sanitize(TrialCommand)), the DDS
// core's cut of outgoing text to the wire's bounds (dds::bounded_text) and the network settings'
// address checks (dds::parse_ipv4, dds::validate_network).
//
// Input: fields separated by NUL bytes — a status's node, role and message, a command's from
// and reason, then network.partition, interfaces and peers (comma-separated); the first byte
// also picks the status' state (any byte, as a peer may send) and a bound for sanitize_text.
// Every property below that does not hold aborts (a finding), as do crashes, hangs and ASan or
// UBSan reports:
//   sanitize_text(t, max): at most max bytes, valid UTF-8, no code point that drives a terminal
//     (config::is_terminal_control), idempotent, and clean text within the bound unchanged;
//   sanitize(status/command): each field as sanitize_text with its wire bound, a state within
//     NodeState;
//   bounded_text(t, max): a prefix of t of at most max bytes, valid UTF-8 when t was;
//   parse_ipv4: what it accepts formats back (inet_ntop) to an address it parses to the same value;
//   validate_network: returns or throws std::invalid_argument, nothing else.
#include <arpa/inet.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "config/utf8.hpp"
#include "transport/dds/dds_transport.hpp"
#include "transport/dds/network_checks.hpp"
#include "transport/text_checks.hpp"

namespace {

using namespace csc;

[[noreturn]] void fail(const char* what, std::string_view in, std::string_view out) {
  std::fprintf(stderr, "fuzz: %s\n  input  (%zu bytes):", what, in.size());
  for (unsigned char c : in) std::fprintf(stderr, " %02x", c);
  std::fprintf(stderr, "\n  output (%zu bytes):", out.size());
  for (unsigned char c : out) std::fprintf(stderr, " %02x", c);
  std::fprintf(stderr, "\n");
  std::abort();
}

bool is_valid_utf8(std::string_view s) { return config::valid_utf8(s) == s; }

bool has_terminal_control(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    char32_t cp = 0;
    const std::size_t n = config::utf8_sequence(s, i, cp);
    if (n == 0) return true;  // not UTF-8 at all: counts as unclean
    if (config::is_terminal_control(cp)) return true;
    i += n;
  }
  return false;
}

void check_text(std::string_view in, std::size_t max_bytes) {
  const std::string out = transport::sanitize_text(in, max_bytes);
  if (out.size() > max_bytes) fail("sanitize_text longer than its bound", in, out);
  if (!is_valid_utf8(out)) fail("sanitize_text result is not valid UTF-8", in, out);
  if (has_terminal_control(out)) fail("sanitize_text result holds a terminal control", in, out);
  if (transport::sanitize_text(out, max_bytes) != out) fail("sanitize_text is not idempotent", in, out);
  if (in.size() <= max_bytes && !has_terminal_control(in) && out != in)
    fail("sanitize_text changed clean text within its bound", in, out);
}

void check_bounded(const std::string& in, std::size_t max_bytes) {
  const std::string out = transport::dds::bounded_text(in, max_bytes);
  if (out.size() > max_bytes) fail("bounded_text longer than its bound", in, out);
  if (in.compare(0, out.size(), out) != 0) fail("bounded_text is not a prefix of its input", in, out);
  if (is_valid_utf8(in) && !is_valid_utf8(out)) fail("bounded_text cut inside a character", in, out);
  if (in.size() <= max_bytes && out != in) fail("bounded_text cut text within its bound", in, out);
}

void check_ipv4(const std::string& text) {
  std::uint32_t a = 0;
  if (!transport::dds::parse_ipv4(text, a)) return;
  in_addr n{};
  n.s_addr = htonl(a);
  char back[INET_ADDRSTRLEN] = {};
  if (inet_ntop(AF_INET, &n, back, sizeof back) == nullptr) fail("parse_ipv4 accepted what inet_ntop cannot format", text, "");
  std::uint32_t b = 0;
  if (!transport::dds::parse_ipv4(back, b) || b != a) fail("parse_ipv4 does not read its own formatting back", text, back);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> v;
  std::size_t p = 0;
  while (p <= s.size() && v.size() < 8) {
    std::size_t e = s.find(sep, p);
    if (e == std::string::npos) e = s.size();
    v.push_back(s.substr(p, e - p));
    p = e + 1;
  }
  return v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const unsigned char head = size > 0 ? data[0] : 0;
  std::vector<std::string> f = split(size > 0 ? input.substr(1) : input, '\0');
  f.resize(8);

  // The whole input as one text, at the wire's bounds and at a small bound of the input's choosing.
  for (std::size_t max : {transport::kMaxRoleBytes, transport::kMaxNodeNameBytes, transport::kMaxTextBytes,
                          static_cast<std::size_t>(head % 8)}) {
    check_text(input, max);
    check_bounded(input, max);
  }

  transport::NodeStatus st;
  st.node = f[0];
  st.role = f[1];
  st.message = f[2];
  st.state = static_cast<transport::NodeState>(head);
  transport::sanitize(st);
  if (st.node != transport::sanitize_text(f[0], transport::kMaxNodeNameBytes) ||
      st.role != transport::sanitize_text(f[1], transport::kMaxRoleBytes) ||
      st.message != transport::sanitize_text(f[2], transport::kMaxTextBytes))
    fail("sanitize(NodeStatus) differs from sanitize_text of its fields", input, st.node + st.role + st.message);
  if (static_cast<std::uint8_t>(st.state) > static_cast<std::uint8_t>(transport::NodeState::Failed))
    fail("sanitize(NodeStatus) left a state outside NodeState", input, "");
  if (head <= static_cast<std::uint8_t>(transport::NodeState::Failed) && static_cast<std::uint8_t>(st.state) != head)
    fail("sanitize(NodeStatus) changed a valid state", input, "");

  transport::TrialCommand c;
  c.from = f[3];
  c.reason = f[4];
  transport::sanitize(c);
  if (c.from != transport::sanitize_text(f[3], transport::kMaxNodeNameBytes) ||
      c.reason != transport::sanitize_text(f[4], transport::kMaxTextBytes))
    fail("sanitize(TrialCommand) differs from sanitize_text of its fields", input, c.from + c.reason);

  transport::NetworkSettings ns;
  ns.partition = f[5];
  ns.interfaces = split(f[6], ',');
  ns.peers = f[7].empty() ? std::vector<std::string>{} : split(f[7], ',');
  for (const auto& a : ns.interfaces) check_ipv4(a);
  for (const auto& a : ns.peers) check_ipv4(a);
  try {
    transport::dds::validate_network(ns, "fastdds");
  } catch (const std::invalid_argument&) {
    // The expected outcome for settings that cannot be used.
  } catch (const std::exception& e) {
    fail("validate_network threw something other than std::invalid_argument", input, e.what());
  }
  return 0;
}

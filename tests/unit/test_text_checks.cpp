// The check of text from the network (transport/text_checks.hpp): bounded, printable UTF-8,
// controls as visible escapes, invalid bytes as U+FFFD, idempotent; applied to statuses and
// commands, and by the in-process transport on delivery as the DDS backends do on receipt
// (those: tests/integration/test_hostile_text.cpp).
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "config/utf8.hpp"
#include "transport/inprocess.hpp"
#include "transport/text_checks.hpp"

using namespace csc;
using transport::sanitize_text;

namespace {

const std::string kFffd = "\xEF\xBF\xBD";
const std::string kEllipsis = "\xE2\x80\xA6";

/// True when `s` is valid UTF-8 with no code point a terminal acts on (C0, DEL, C1) — checked
/// by decoding, independently of the function under test.
bool printable_utf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    char32_t cp = 0;
    const std::size_t n = config::utf8_sequence(s, i, cp);
    if (n == 0 || cp < 0x20 || (cp >= 0x7F && cp <= 0x9F) || cp == 0x202E) return false;
    i += n;
  }
  return true;
}

}  // namespace

TEST(TextChecks, PrintableUtf8IsKeptAndEveryControlBecomesAVisibleEscape) {
  const std::string ok = "slave \xC3\xA9t\xC3\xA9 \xE6\x97\xA5\xE6\x9C\xAC: \"quoted\" \\ # - {x} 100 %";
  EXPECT_EQ(sanitize_text(ok, 256), ok);
  EXPECT_EQ(sanitize_text("\x1b[2J\x1b]0;owned\x07", 256), "\\x1b[2J\\x1b]0;owned\\x07");
  EXPECT_EQ(sanitize_text("a\nb\rc\td\be", 256), "a\\x0ab\\x0dc\\x09d\\x08e");
  EXPECT_EQ(sanitize_text(std::string("nul\0x", 5), 256), "nul\\x00x");
  EXPECT_EQ(sanitize_text("del\x7f", 256), "del\\x7f");
  EXPECT_EQ(sanitize_text("csi\xC2\x9B" "31m", 256), "csi\\x9b31m");                // C1 CSI
  EXPECT_EQ(sanitize_text("\xE2\x80\xAE" "txt.exe", 256), "\\u202etxt.exe");        // right-to-left override
  EXPECT_EQ(sanitize_text("line\xE2\x80\xA8sep", 256), "line\\u2028sep");
}

TEST(TextChecks, BytesThatAreNotUtf8BecomeOneReplacementCharacterEach) {
  EXPECT_EQ(sanitize_text("a\xFFz", 256), "a" + kFffd + "z");
  EXPECT_EQ(sanitize_text("a\x80z", 256), "a" + kFffd + "z");                       // stray continuation
  EXPECT_EQ(sanitize_text("a\xC0\xAFz", 256), "a" + kFffd + kFffd + "z");           // overlong '/'
  EXPECT_EQ(sanitize_text("a\xED\xA0\x80z", 256), "a" + kFffd + kFffd + kFffd + "z");  // surrogate
  EXPECT_EQ(sanitize_text("a\xE6\x97", 256), "a" + kFffd + kFffd);                  // truncated at the end
  EXPECT_EQ(config::valid_utf8("a\xC0\xAF\xE6\x97\xA5"), "a" + kFffd + kFffd + "\xE6\x97\xA5");
}

TEST(TextChecks, LongTextIsCutAtACharacterBoundaryWithAnEllipsis) {
  std::string long_text;
  for (int i = 0; i < 5000; ++i) long_text += "\xC3\xA9";  // 10 kB of 'é'
  const std::string s = sanitize_text(long_text, 256);
  EXPECT_LE(s.size(), 256u);
  EXPECT_GE(s.size(), 250u);
  ASSERT_GE(s.size(), kEllipsis.size());
  EXPECT_EQ(s.substr(s.size() - kEllipsis.size()), kEllipsis);
  EXPECT_EQ(long_text.compare(0, s.size() - kEllipsis.size(), s, 0, s.size() - kEllipsis.size()), 0) << "a prefix";
  EXPECT_TRUE(printable_utf8(s));
  // Escapes count against the bound too: 10 kB of ESC.
  const std::string esc = sanitize_text(std::string(10000, '\x1b'), 64);
  EXPECT_LE(esc.size(), 64u);
  EXPECT_EQ(esc.substr(0, 8), "\\x1b\\x1b");
  // Exactly at the bound: kept whole.
  EXPECT_EQ(sanitize_text(std::string(256, 'x'), 256), std::string(256, 'x'));
  EXPECT_EQ(sanitize_text(std::string(257, 'x'), 256), std::string(253, 'x') + kEllipsis);
}

TEST(TextChecks, AnyBytesComeOutBoundedPrintableAndUnchangedBySecondPass) {
  std::mt19937 rng(21);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 600);
  for (int k = 0; k < 2000; ++k) {
    std::string in(static_cast<std::size_t>(len(rng)), '\0');
    for (auto& c : in) c = static_cast<char>(byte(rng));
    const std::string once = sanitize_text(in, 256);
    ASSERT_LE(once.size(), 256u);
    ASSERT_TRUE(printable_utf8(once)) << k;
    ASSERT_EQ(sanitize_text(once, 256), once) << k;
  }
}

TEST(TextChecks, StatusAndCommandFieldsAreBoundedAndAnUnknownStateReadsAsStarting) {
  transport::NodeStatus s;
  s.node.assign(100, 'n');
  s.node.push_back('\x1b');
  s.role = "master\n";
  s.message = std::string(1000, 'm');
  s.state = static_cast<transport::NodeState>(200);
  transport::sanitize(s);
  EXPECT_LE(s.node.size(), transport::kMaxNodeNameBytes);
  EXPECT_EQ(s.role, "master\\x0a");
  EXPECT_LE(s.message.size(), transport::kMaxTextBytes);
  EXPECT_EQ(s.state, transport::NodeState::Starting);
  transport::NodeStatus running;
  running.state = transport::NodeState::Failed;
  transport::sanitize(running);
  EXPECT_EQ(running.state, transport::NodeState::Failed) << "known states are kept";

  transport::TrialCommand c;
  c.from = "evil\x1b[31m";
  c.reason = std::string(300, 'r');
  transport::sanitize(c);
  EXPECT_EQ(c.from, "evil\\x1b[31m");
  EXPECT_LE(c.reason.size(), transport::kMaxTextBytes);
}

TEST(TextChecks, TheInProcessTransportDeliversCheckedText) {
  transport::InProcessNetwork net;
  auto a = net.transport_for("a");
  auto b = net.transport_for("b");
  auto tx = a->make_control_channel("a");
  auto rx = b->make_control_channel("b");
  transport::NodeStatus got;
  transport::TrialCommand cmd;
  int statuses = 0, commands = 0;
  rx->on_status([&](const transport::NodeStatus& s, std::int64_t) { got = s, ++statuses; });
  rx->on_command([&](const transport::TrialCommand& c, std::int64_t) { cmd = c, ++commands; });
  transport::NodeStatus s;
  s.node = "a\x1b[2J";
  s.message = "\x1b]0;owned\x07\n\xFF";
  tx->publish_status(s);
  transport::TrialCommand c;
  c.kind = transport::CommandKind::EmergencyStop;
  c.from = "x\r";
  c.reason = "\x9b";
  tx->send_command(c);
  ASSERT_EQ(statuses, 1);
  ASSERT_EQ(commands, 1);
  EXPECT_EQ(got.node, "a\\x1b[2J");
  EXPECT_EQ(got.message, "\\x1b]0;owned\\x07\\x0a" + kFffd);
  EXPECT_EQ(cmd.from, "x\\x0d");
  EXPECT_EQ(cmd.reason, kFffd) << "a lone 0x9b byte is not UTF-8";
}

// Config loader: marks, duplicates, aliases, typed reads, unknown keys, overrides.
#include <gtest/gtest.h>

#include "config/excerpt.hpp"
#include "config/section.hpp"
#include "config/value.hpp"

using namespace csc::config;

namespace {
ConfigError expect_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return ConfigError(Mark{}, "", "");
}
}  // namespace

TEST(Config, NumberWithMarkAndRange) {
  Value v = parse_text("design:\n  p: 2.5\n  q: -1\n", "t.yaml");
  Section root(v, "", nullptr);
  Section d = root.section("design");
  EXPECT_DOUBLE_EQ(d.number("p", {"1/s", 0, 100, true}), 2.5);
  auto e = expect_error([&] { d.number("q", {"1/s", 0, 100, true}); });
  EXPECT_EQ(e.mark().line, 3);
  EXPECT_EQ(e.key(), "design.q");
  EXPECT_NE(std::string(e.what()).find("t.yaml:3:"), std::string::npos) << e.what();
  EXPECT_NE(e.problem().find("(0, 100]"), std::string::npos) << e.what();
}

TEST(Config, DuplicateKeyIsRefusedAtTheSecondOccurrence) {
  auto e = expect_error([] { parse_text("a: 1\nb:\n  c: 1\n  c: 2\n", "d.yaml"); });
  EXPECT_EQ(e.mark().line, 4);
  EXPECT_EQ(e.key(), "b.c");
  EXPECT_NE(e.problem().find("duplicate"), std::string::npos);
  EXPECT_NE(e.problem().find("line 3"), std::string::npos);
}

TEST(Config, NonFiniteAndWrongTypesAreRefused) {
  Value v = parse_text("a: .nan\nb: .inf\nc: \"3\"\nd: [1, 2]\ne: 1e999\nf: abc\n", "n.yaml");
  Section s(v, "", nullptr);
  for (const char* k : {"a", "b", "c", "d", "e", "f"}) {
    auto e = expect_error([&] { s.number(k, {}); });
    EXPECT_EQ(e.key(), k);
    EXPECT_NE(e.problem().find("expected a finite number"), std::string::npos) << e.what();
  }
}

TEST(Config, MissingKeyNamesTheSection) {
  Value v = parse_text("design:\n  p: 1\n", "m.yaml");
  Section d = Section(v, "", nullptr).section("design");
  auto e = expect_error([&] { d.number("q", {}); });
  EXPECT_EQ(e.key(), "design.q");
  EXPECT_EQ(e.mark().line, 2);
  EXPECT_NE(e.problem().find("missing"), std::string::npos);
}

TEST(Config, UnknownKeysAreRejectedWithTheKnownOnesListed) {
  Value v = parse_text("design:\n  p: 1\n  qq: 2\n", "u.yaml");
  Section d = Section(v, "", nullptr).section("design");
  d.number("p", {});
  d.number_or("q", 3, {});
  auto e = expect_error([&] { check_unknown_keys(v); });
  EXPECT_EQ(e.key(), "design.qq");
  EXPECT_EQ(e.mark().line, 3);
  EXPECT_NE(e.problem().find("p, q"), std::string::npos) << e.what();
}

TEST(Config, AliasesExpandWithinBudgetAndBombsAreRefused) {
  Value ok = parse_text("a: &x {k: 1}\nb: *x\n", "a.yaml");
  EXPECT_EQ(ok.find("b")->value.find("k")->value.scalar, "1");
  std::string bomb = "a: &a [1,1,1,1,1,1,1,1,1,1]\n";
  for (int i = 0; i < 8; ++i) {
    bomb += std::string(1, char('b' + i)) + ": &" + char('b' + i) + " [";
    for (int j = 0; j < 10; ++j) bomb += std::string(j ? "," : "") + "*" + char('a' + i);
    bomb += "]\n";
  }
  auto e = expect_error([&] { parse_text(bomb, "bomb.yaml"); });
  EXPECT_NE(e.problem().find("alias"), std::string::npos) << e.what();
}

TEST(Config, InvalidYamlHasALine) {
  auto e = expect_error([] { parse_text("a: [1, 2\nb: 3\n", "bad.yaml"); });
  EXPECT_GT(e.mark().line, 0);
  EXPECT_NE(e.problem().find("invalid YAML"), std::string::npos);
}

TEST(Config, AnUnclosedFlowCollectionOrQuoteIsNamedWhereItBegan) {
  // yaml-cpp notices an unclosed '[' where the next line breaks it; the error also names the '['.
  auto e = expect_error([] { parse_text("a: 1\nb:\n  c: 2\n  d: [1, 2\n  e: 3\nf: 4\n", "s.yaml"); });
  EXPECT_EQ(e.mark().line, 5);
  EXPECT_NE(e.problem().find("invalid YAML: while parsing a flow sequence started at line 4, column 6: "), std::string::npos)
      << e.what();
  EXPECT_NE(e.problem().find("']'"), std::string::npos) << e.what();
  e = expect_error([] { parse_text("a:\n  m: {x: 1, y: 2\n  e: 3\n", "m.yaml"); });
  EXPECT_NE(e.problem().find("while parsing a flow mapping started at line 2, column 6"), std::string::npos) << e.what();
  // The innermost open one: the '[' inside the '{' is what a '}' cannot close.
  e = expect_error([] { parse_text("a: {b: [1, 2}\n", "n.yaml"); });
  EXPECT_NE(e.problem().find("while parsing a flow sequence started at line 1, column 8"), std::string::npos) << e.what();
  // A flow map left open in a list: yaml-cpp's scanner fails before its parser opened the map,
  // so it is found in the text (brackets in quotes and comments do not count).
  e = expect_error([] { parse_text("c: \"[not\"  # {not\na:\n  - {x: 1, y: [2, 3]\n  - {z: '{'}\n", "l.yaml"); });
  EXPECT_EQ(e.mark().line, 4);
  EXPECT_NE(e.problem().find("while parsing a flow mapping started at line 3, column 5: "), std::string::npos) << e.what();
  EXPECT_NE(e.problem().find("'}'"), std::string::npos) << e.what();
  // A quote left open runs to the end of the file, which yaml-cpp accepts: refused here.
  e = expect_error([] { parse_text("a: 1\nb: \"open\nc: 3\nd: 4\n", "q.yaml"); });
  EXPECT_EQ(e.mark().line, 5) << "the end of the file, where it was noticed";
  EXPECT_NE(e.problem().find("while scanning a quoted scalar started at line 2, column 4: found the end of the file"),
            std::string::npos)
      << e.what();
  e = expect_error([] { parse_text("a: 'it''s open\n", "s.yaml"); });
  EXPECT_NE(e.problem().find("started at line 1, column 4"), std::string::npos) << e.what();
  // Positive controls: closed quotes with escaped quotes inside, over several lines.
  const Value v = parse_text("a: \"say \\\"hi\\\"\"\nb: 'it''s'\nc: \"two\n  lines\"\n", "ok.yaml");
  EXPECT_EQ(v.find("a")->value.scalar, "say \"hi\"");
  EXPECT_EQ(v.find("b")->value.scalar, "it's");
  EXPECT_EQ(v.find("c")->value.scalar, "two lines");
}

TEST(Config, ToYamlWritesEveryValueSoThatParsingGivesItBack) {
  const std::vector<std::string> hostile = {"q\"uote", "back\\slash", "new\nline", "a: b", "# not a comment", "- item",
                                            "{x: 1}", "[1]", "esc\x1b[2Jbel\x07", std::string("nul\0byte", 8), "tab\tcr\r",
                                            "del\x7f", "\xC2\x9B csi", "\xE2\x80\xAE rlo", "\xC3\xA9t\xC3\xA9 \xE6\x97\xA5",
                                            "true", "12", "null", "~", "", " lead", "trail ", "'", "*alias", "&anchor",
                                            "!tag", "%directive", "@at", "`tick", std::string(10000, 'k') + "\n\"#"};
  Value root;
  root.kind = Value::Kind::Map;
  auto add = [&](const std::string& key, Value v) {
    Value::Entry e;
    e.key = key;
    e.value = std::move(v);
    root.entries.push_back(std::move(e));
  };
  for (std::size_t i = 0; i < hostile.size(); ++i) {
    Value s;
    s.kind = Value::Kind::Scalar;
    s.quoted = true;
    s.scalar = hostile[i];
    add("k" + std::to_string(i), s);
    add(hostile[i].substr(0, 200) + " as key " + std::to_string(i), s);
  }
  Value plain = parse_text("n: 12\nb: true\nl: [1, {x: 2}, []]\nm: {}\nz: ~\n", "plain.yaml");
  for (auto& e : plain.entries) add(e.key, e.value);
  const std::string text = to_yaml(root);
  for (char c : text) ASSERT_TRUE(c == '\n' || (c >= 0x20 && c < 0x7f)) << "the file is printable ASCII";
  const Value back = parse_text(text, "back.yaml");
  ASSERT_EQ(back.entries.size(), root.entries.size()) << text.substr(0, 2000);
  for (std::size_t i = 0; i < root.entries.size(); ++i) {
    const auto& w = root.entries[i];
    const auto& r = back.entries[i];
    EXPECT_EQ(r.key, w.key);
    EXPECT_EQ(r.value.kind, w.value.kind) << w.key;
    EXPECT_EQ(r.value.scalar, w.value.scalar) << w.key;
    EXPECT_EQ(r.value.quoted, w.value.quoted) << w.key;
  }
  EXPECT_EQ(back.find("l")->value.items.size(), 3u);
  EXPECT_TRUE(back.find("m")->value.is_map());
  EXPECT_TRUE(back.find("z")->value.is_null());
  // Bytes that are not UTF-8 read back as one U+FFFD each (yaml-cpp alone would decode the
  // overlong "\xC0\xAF" as '/').
  Value bad;
  bad.kind = Value::Kind::Map;
  Value::Entry e;
  e.key = "k";
  e.value.kind = Value::Kind::Scalar;
  e.value.quoted = true;
  e.value.scalar = "a\xFF" "b\xC0\xAF" "c\x80";
  bad.entries.push_back(e);
  EXPECT_EQ(parse_text(to_yaml(bad), "bad.yaml").find("k")->value.scalar,
            "a\xEF\xBF\xBD" "b\xEF\xBF\xBD\xEF\xBF\xBD" "c\xEF\xBF\xBD");
}

TEST(Config, ErrorMessagesQuoteAValueWithoutAnythingThatDrivesATerminal) {
  EXPECT_EQ(excerpt("a\x1b[2J\xC2\x9B" "b\xFF" "c\xE2\x80\xAE" "d\n\t\xC3\xA9"), "a\\x1b[2J\\x9bb\\xffc\\u202ed\\n\\t\xC3\xA9");
  const std::string cut = excerpt(std::string(100, 'x'));
  EXPECT_EQ(cut, std::string(60, 'x') + "\xE2\x80\xA6 (100 bytes)");
  // Where it reaches the terminal: a value the loader refuses.
  Value v = parse_text("p: \"\\e]0;title\\a\"\n", "t.yaml");
  auto e = expect_error([&] { Section(v, "", nullptr).number("p", {"", 0, 1, false}); });
  EXPECT_NE(std::string(e.what()).find("\\x1b]0;title\\x07"), std::string::npos) << e.what();
  EXPECT_EQ(std::string(e.what()).find('\x1b'), std::string::npos) << e.what();
}

TEST(Config, OverrideReplacesAndCreates) {
  Value v = parse_text("design:\n  p: 1\nlist: [1, 2]\n", "o.yaml");
  apply_override(v, "design.p=4.5");
  apply_override(v, "design.q=6");
  apply_override(v, "list.1=7");
  Section d = Section(v, "", nullptr).section("design");
  EXPECT_DOUBLE_EQ(d.number("p", {}), 4.5);
  EXPECT_DOUBLE_EQ(d.number("q", {}), 6);
  EXPECT_EQ(v.find("list")->value.items[1].scalar, "7");
  apply_override(v, "design.p=abc");
  auto e = expect_error([&] { d.number("p", {}); });
  EXPECT_EQ(e.mark().source, "--set design.p=abc");
  EXPECT_THROW(apply_override(v, "list.5=1"), ConfigError);
  EXPECT_THROW(apply_override(v, "noequals"), ConfigError);
}

TEST(Config, ChoiceAndSchema) {
  Schema schema;
  Value v = parse_text("kind: sine\n", "c.yaml");
  Section s(v, "", &schema);
  EXPECT_EQ(s.choice("kind", {"constant", "sine"}, {"delay profile"}), "sine");
  EXPECT_THROW(s.choice("kind", {"constant"}, {}), ConfigError);
  s.number_or("T_s", 0.5, {"s", 0, 10, false, "delay"});
  EXPECT_EQ(schema.entries().at("T_s").unit, "s");
  EXPECT_NE(schema.markdown().find("`kind`"), std::string::npos);
}

TEST(Config, TooBigAndEmptyFiles) {
  ParseLimits lim;
  lim.max_bytes = 10;
  EXPECT_THROW(parse_text("a: 1234567890\n", "big.yaml", lim), ConfigError);
  EXPECT_THROW(parse_text("", "empty.yaml"), ConfigError);
  EXPECT_THROW(parse_file("/nonexistent/file.yaml"), ConfigError);
}

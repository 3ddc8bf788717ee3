// network.security in the trial loader: "{node}" and relative paths resolved per node, a node's
// override of single keys, missing files refused at their key, per-node identities split
// processes, and the launcher's identity (Trial::network_for). No DDS here (the credentials
// are empty files: the loader only checks that they can be read).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "config/value.hpp"
#include "runtime/trial.hpp"
#include "support/security_yaml.hpp"
#include "support/process.hpp"
#include "support/reference.hpp"

using namespace csc;
using namespace std::chrono_literals;

namespace {

std::string base_text() {
  std::ifstream in(test::source_path("config/ch6_nodelay.yaml"));
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

const std::string kSecurity = std::string("network:\n") + test::kSecurityBlock;

struct Dir {
  test::TempDir dir{"security-config"};
  Dir() {
    std::filesystem::create_directories(dir / "creds");
    for (const char* n : {"operator", "master", "slave", "launcher", "other"})
      for (const char* ext : {".pem", ".key", ".permissions.p7s"}) std::ofstream(dir / (std::string("creds/") + n + ext));
    for (const char* n : {"operator", "master", "slave", "launcher", "other"})
      std::filesystem::permissions(dir / (std::string("creds/") + n + ".key"), std::filesystem::perms::owner_read |
                                                                                  std::filesystem::perms::owner_write);
    std::ofstream(dir / "creds/ca.pem");
    std::ofstream(dir / "creds/governance.p7s");
  }
  std::string write(const std::string& text) const {
    const std::string p = dir / "trial.yaml";
    std::ofstream(p) << text;
    return p;
  }
};

std::string error_of(const std::string& path, const std::vector<std::string>& overrides = {}) {
  try {
    runtime::load_trial(path, overrides);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SecurityConfig, AbsentMeansUnsecured) {
  Dir d;
  const auto t = runtime::load_trial(d.write(base_text()), {});
  EXPECT_FALSE(t->network.security.enabled());
  for (const auto& n : t->nodes) EXPECT_FALSE(n.network.security.enabled()) << n.name;
}

TEST(SecurityConfig, NodeSubstitutionAndRelativePathsResolvePerNode) {
  Dir d;
  const auto t = runtime::load_trial(d.write(base_text() + kSecurity), {});
  const std::string creds = std::filesystem::path(d.dir / "creds").lexically_normal().string();
  for (const auto& n : t->nodes) {
    const auto& s = n.network.security;
    EXPECT_TRUE(s.enabled());
    EXPECT_EQ(s.identity_ca, creds + "/ca.pem");
    EXPECT_EQ(s.governance, creds + "/governance.p7s");
    EXPECT_EQ(s.certificate, creds + "/" + n.name + ".pem");
    EXPECT_EQ(s.private_key, creds + "/" + n.name + ".key");
    EXPECT_EQ(s.permissions, creds + "/" + n.name + ".permissions.p7s");
  }
  // The trial-level settings keep the template; the launcher gets its own identity.
  EXPECT_EQ(t->network.security.certificate, "creds/{node}.pem");
  EXPECT_EQ(t->network_for("launcher").security.certificate, creds + "/launcher.pem");
  EXPECT_THROW(t->network_for("nobody"), std::invalid_argument);  // creds/nobody.pem does not exist
  // Different identities: one process (participant) per node.
  EXPECT_EQ(t->processes.size(), t->nodes.size());
}

TEST(SecurityConfig, PerHostProcessesSplitNodesWithOwnIdentities) {
  Dir d;
  const auto t = runtime::load_trial(d.write(base_text() + kSecurity), {"runtime.processes=per_host"});
  EXPECT_EQ(t->processes.size(), t->nodes.size());
  // A shared identity (no {node}) lets them share one process again.
  const auto shared =
      runtime::load_trial(d.write(base_text() + kSecurity),
                          {"runtime.processes=per_host", "network.security.certificate=creds/other.pem",
                           "network.security.private_key=creds/other.key",
                           "network.security.permissions=creds/other.permissions.p7s"});
  EXPECT_EQ(shared->processes.size(), 1u);
}

TEST(SecurityConfig, NamedProcessWithTwoIdentitiesIsRefused) {
  Dir d;
  const std::string e =
      error_of(d.write(base_text() + kSecurity), {"nodes.master.process=both", "nodes.slave.process=both"});
  EXPECT_NE(e.find("share one DDS participant"), std::string::npos) << e;
  EXPECT_NE(e.find("network.security credentials differ"), std::string::npos) << e;
}

TEST(SecurityConfig, NodeOverridesSingleKeys) {
  Dir d;
  const auto t = runtime::load_trial(d.write(base_text() + kSecurity),
                                     {"nodes.slave.network.security.permissions=creds/other.permissions.p7s"});
  const std::string creds = std::filesystem::path(d.dir / "creds").lexically_normal().string();
  EXPECT_EQ(t->node("slave")->network.security.permissions, creds + "/other.permissions.p7s");
  EXPECT_EQ(t->node("slave")->network.security.certificate, creds + "/slave.pem");
  EXPECT_EQ(t->node("master")->network.security.permissions, creds + "/master.permissions.p7s");
}

TEST(SecurityConfig, MissingFileIsRefusedAtItsKey) {
  Dir d;
  std::filesystem::remove(d.dir / "creds/slave.key");
  const std::string e = error_of(d.write(base_text() + kSecurity));
  EXPECT_NE(e.find("network.security.private_key"), std::string::npos) << e;
  EXPECT_NE(e.find("creds/slave.key"), std::string::npos) << e;
  const std::string b = base_text();
  ASSERT_EQ(b.back(), '\n');
  const auto line = std::count(b.begin(), b.end(), '\n') + 7;  // private_key: 7th line of kSecurity
  EXPECT_NE(e.find(".yaml:" + std::to_string(line) + ":"), std::string::npos) << "line " << line << ": " << e;
  // A node's own key is named at the node.
  const std::string n = error_of(d.write(base_text() + kSecurity), {"nodes.master.network.security.private_key=nope.key"});
  EXPECT_NE(n.find("nodes.master.network.security.private_key"), std::string::npos) << n;
}

// Like ssh, the loader refuses a private key that other users may read or write.
TEST(SecurityConfig, APrivateKeyOthersMayReadIsRefusedAtItsKey) {
  Dir d;
  const std::string trial = d.write(base_text() + kSecurity);
  EXPECT_EQ(error_of(trial), "") << "positive control: every key 0600";
  namespace fs = std::filesystem;
  for (const fs::perms p : {fs::perms::group_read, fs::perms::others_read, fs::perms::others_write}) {
    fs::permissions(d.dir / "creds/slave.key", fs::perms::owner_read | fs::perms::owner_write | p);
    const std::string e = error_of(trial);
    EXPECT_NE(e.find("key 'network.security.private_key'"), std::string::npos) << e;
    EXPECT_NE(e.find("creds/slave.key (for slave) has mode 06"), std::string::npos) << e;
    EXPECT_NE(e.find("chmod 600"), std::string::npos) << e;
  }
}

// scripts/security gives every private key mode 0600 whatever the umask, and tightens a key
// it reuses (one copied with a looser mode, or made by an older version).
TEST(SecurityConfig, TheCredentialsScriptKeepsEveryPrivateKeyTheOwnersOnly) {
  test::TempDir d("security-modes");
  namespace fs = std::filesystem;
  const std::string creds = d / "creds";
  const std::string script = test::source_path("scripts/security");
  auto make = [&](const std::string& log) {
    return test::run({"/bin/sh", "-c", "umask 000; exec /bin/bash \"$0\" \"$1\" master slave --domain 7", script, creds}, 60s,
                     d / log);
  };
  const auto first = make("first.out");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  std::size_t keys = 0;
  for (const auto& e : fs::directory_iterator(creds)) {
    const auto perms = fs::status(e.path()).permissions();
    if (e.path().extension() == ".key") {
      ++keys;
      EXPECT_EQ(perms & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write) << e.path();
    }
  }
  EXPECT_EQ(keys, 4u) << "ca, master, slave, launcher";
  EXPECT_EQ(fs::status(creds).permissions() & fs::perms::all, fs::perms::owner_all) << "it holds the CA's key";
  fs::permissions(creds + "/slave.key", fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);
  const auto again = make("again.out");
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_EQ(fs::status(creds + "/slave.key").permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_NE(again.output.find("slave.key"), std::string::npos) << "it says so:\n" << again.output;
}

TEST(SecurityConfig, IncompleteSectionAndUnknownKeyAreRefused) {
  Dir d;
  const std::string e = error_of(d.write(base_text() + "network:\n  security:\n    identity_ca: creds/ca.pem\n"));
  EXPECT_NE(e.find("expected key 'permissions_ca' too"), std::string::npos) << e;
  const std::string u = error_of(d.write(base_text() + kSecurity + "    certifcate: creds/master.pem\n"));
  EXPECT_NE(u.find("network.security.certifcate"), std::string::npos) << u;
  EXPECT_NE(u.find("unknown key"), std::string::npos) << u;
}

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
#include "support/reference.hpp"

using namespace csc;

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

TEST(SecurityConfig, IncompleteSectionAndUnknownKeyAreRefused) {
  Dir d;
  const std::string e = error_of(d.write(base_text() + "network:\n  security:\n    identity_ca: creds/ca.pem\n"));
  EXPECT_NE(e.find("expected key 'permissions_ca' too"), std::string::npos) << e;
  const std::string u = error_of(d.write(base_text() + kSecurity + "    certifcate: creds/master.pem\n"));
  EXPECT_NE(u.find("network.security.certifcate"), std::string::npos) << u;
  EXPECT_NE(u.find("unknown key"), std::string::npos) << u;
}

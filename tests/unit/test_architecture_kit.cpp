// The parts architectures are assembled from (control/architecture_kit): node names, the
// delayed loop, k × l roles and links, bilateral port order, given-or-solved gains and the
// per-node keys.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "config/section.hpp"
#include "config/value.hpp"
#include "control/architecture_kit.hpp"

namespace csc::control {
namespace {

std::vector<std::string> port_names(const std::vector<PortTemplate>& ports) {
  std::vector<std::string> n;
  for (const auto& p : ports) n.push_back(p.name);
  return n;
}

const RoleTemplate& node(const std::vector<RoleTemplate>& roles, const std::string& name) {
  for (const auto& r : roles)
    if (r.node() == name) return r;
  ADD_FAILURE() << "no node " << name;
  return roles.front();
}

TEST(ArchitectureKit, NodeIndexAcceptsOnlyTheNamedRange) {
  EXPECT_EQ(node_index("master1", "master", 2), 0);
  EXPECT_EQ(node_index("master2", "master", 2), 1);
  EXPECT_EQ(node_index("master3", "master", 2), -1);
  EXPECT_EQ(node_index("master0", "master", 2), -1);
  EXPECT_EQ(node_index("master01", "master", 2), -1);
  EXPECT_EQ(node_index("master", "master", 2), -1);
  EXPECT_EQ(node_index("masterx", "master", 2), -1);
  EXPECT_EQ(node_index("slave1", "master", 2), -1);
  EXPECT_EQ(node_index("slave12", "slave", 12), 11);
  EXPECT_EQ(one_based(0), "1");
}

TEST(ArchitectureKit, DelayedLoopSharesOneMatrixPerDelayInAscendingOrder) {
  DelayedLoop loop(2);
  loop.A0()(0, 1) += 1.0;
  loop.add(0.0, 1, 0, 2.0);   // no delay: into A0
  loop.add(-1.0, 1, 1, 3.0);  // likewise
  loop.add(0.2, 1, 0, 4.0);
  loop.add(0.1, 1, 1, 5.0);
  loop.add(0.2, 1, 0, 0.5);   // same delay, same entry: summed
  const design::DelaySystem s = loop.delay_system();
  EXPECT_EQ(s.A0(0, 1), 1.0);
  EXPECT_EQ(s.A0(1, 0), 2.0);
  EXPECT_EQ(s.A0(1, 1), 3.0);
  ASSERT_EQ(s.delayed.size(), 2u);
  EXPECT_EQ(s.delayed[0].tau, 0.1);
  EXPECT_EQ(s.delayed[0].A(1, 1), 5.0);
  EXPECT_EQ(s.delayed[1].tau, 0.2);
  EXPECT_EQ(s.delayed[1].A(1, 0), 4.5);
  EXPECT_EQ(s.delayed[1].A.cwiseAbs().sum(), 4.5);
}

TEST(ArchitectureKit, MultilateralRolesConnectEveryMasterWithEverySlaveInPortOrder) {
  const auto r = multilateral_roles({"csc_x_", "state", 2}, 2, 3);
  ASSERT_EQ(r.size(), 2u + 2u + 3u);
  const RoleTemplate& m2 = node(r, "master2");
  EXPECT_EQ(m2.role, "master");
  EXPECT_EQ(port_names(m2.inputs),
            (std::vector<std::string>{"operator_force", "slave1_state", "slave2_state", "slave3_state"}));
  EXPECT_EQ(m2.inputs[0].peer, "operator2");
  EXPECT_EQ(m2.inputs[3].peer, "slave3");
  EXPECT_EQ(m2.inputs[3].topic, "csc_x_slave_state");
  EXPECT_EQ(m2.inputs[3].width, 2);
  EXPECT_EQ(port_names(m2.outputs), (std::vector<std::string>{"master_state", "master_force", "reflected_force"}));
  const RoleTemplate& s3 = node(r, "slave3");
  EXPECT_EQ(port_names(s3.inputs),
            (std::vector<std::string>{"master1_state", "master1_force", "master2_state", "master2_force"}));
  EXPECT_EQ(s3.inputs[3].peer, "master2");
  EXPECT_EQ(s3.inputs[3].width, 1);
  EXPECT_EQ(node(r, "operator1").inputs[0].peer, "master1");
}

TEST(ArchitectureKit, MultilateralLinksCarryTheDesignDelaysOfEachDirection) {
  Eigen::MatrixXd T_s(3, 2), T_m(2, 3);  // T_s(j, i): master i → slave j; T_m(i, j): slave j → master i
  T_s << 0.01, 0.02, 0.03, 0.04, 0.05, 0.06;
  T_m << 0.11, 0.12, 0.13, 0.14, 0.15, 0.16;
  LinkDelays d = multilateral_links(T_s, T_m);
  EXPECT_EQ(d.size(), 2u * 2u + 2u * 2u * 3u);
  EXPECT_EQ(d.at("master2_to_slave3"), 0.06);
  EXPECT_EQ(d.at("slave3_to_master2"), 0.16);
  EXPECT_EQ(d.at("operator1_to_master1"), 0.0);
  EXPECT_EQ(largest_delay_deviation(d, T_s, T_m), 0.0);
  d["slave1_to_master2"] += 0.25;
  EXPECT_DOUBLE_EQ(largest_delay_deviation(d, T_s, T_m), 0.25);
  d.erase("master1_to_slave1");  // a missing link counts as injected 0
  EXPECT_DOUBLE_EQ(largest_delay_deviation(d, T_s, T_m), 0.25);
  d.erase("slave1_to_master2");
  EXPECT_DOUBLE_EQ(largest_delay_deviation(d, T_s, T_m), 0.14);
}

TEST(ArchitectureKit, BilateralRolesKeepThePortOrderTheLawsIndex) {
  const auto r = three_channel_roles("csc_", 2);
  ASSERT_EQ(r.size(), 3u);
  const RoleTemplate& m = node(r, "master");
  EXPECT_EQ(port_names(m.inputs), (std::vector<std::string>{"operator_force", "slave_composite"}));
  EXPECT_EQ(port_names(m.outputs), (std::vector<std::string>{"master_composite", "master_force", "reflected_force"}));
  EXPECT_EQ(m.inputs[1].peer, "slave");
  EXPECT_EQ(m.outputs[1].topic, "csc_master_force");
  EXPECT_EQ(m.outputs[2].width, 2);
  const RoleTemplate& s = node(r, "slave");
  EXPECT_EQ(port_names(s.inputs), (std::vector<std::string>{"master_composite", "master_force"}));
  EXPECT_EQ(s.inputs[0].peer, "master");
  EXPECT_EQ(port_names(s.outputs), (std::vector<std::string>{"slave_composite"}));
  const auto e = bilateral_roles({{"master_velocity", "t_mv", seam::StreamKind::Composite, 1}},
                                 {{"slave_velocity", "t_sv", seam::StreamKind::Composite, 1},
                                  {"slave_force", "t_sf", seam::StreamKind::Force, 1}});
  EXPECT_EQ(port_names(node(e, "master").inputs),
            (std::vector<std::string>{"operator_force", "slave_velocity", "slave_force"}));
  EXPECT_EQ(port_names(node(e, "slave").outputs), (std::vector<std::string>{"slave_velocity", "slave_force"}));
  EXPECT_EQ(node(e, "slave").outputs[1].kind, seam::StreamKind::Force);
}

struct TestDesign {
  double gains = 0;
  std::vector<double> regular;
  std::vector<int> discarded;
  std::string rule;
};

TEST(ArchitectureKit, GivenGainsStandForTheOnlyRegularSolutionAndSkipTheSolver) {
  const config::Value doc = config::parse_text("gains: {g: 2.5}\nother: 1\n", "kit.yaml");
  const config::Section d(doc, "", nullptr);
  const auto read_g = [](const config::Section& g) { return g.number("g", {"", -10, 10, false, "test gain"}); };
  GivenGains<double> given;
  given.read(d, read_g);
  ASSERT_TRUE(given.given());
  EXPECT_EQ(given.value(), 2.5);
  int solves = 0;
  const auto solve = [&] {
    ++solves;
    return TestDesign{7.0, {7.0, 8.0}, {}, "solved"};
  };
  const TestDesign g = given_or_solved<TestDesign>(given, solve);
  EXPECT_EQ(solves, 0);
  EXPECT_EQ(g.gains, 2.5);
  EXPECT_EQ(g.regular, std::vector<double>{2.5});
  EXPECT_EQ(g.rule, kGivenGainsRule);

  const config::Value none = config::parse_text("other: 1\n", "kit.yaml");
  given.read(config::Section(none, "", nullptr), read_g);
  EXPECT_FALSE(given.given());
  const TestDesign s = given_or_solved<TestDesign>(given, solve);
  EXPECT_EQ(solves, 1);
  EXPECT_EQ(s.rule, "solved");
  EXPECT_EQ(given_gains_residual("residual of the design conditions", 0.000123456),
            "given gains: largest residual of the design conditions 0.000123");
}

TEST(ArchitectureKit, PerNodeKeysTakeOneValueForAllOrOnePerNode) {
  const config::Value doc = config::parse_text("one: 2\nthree: [1, 2, 3]\ntwo: [1, 2]\n", "kit.yaml");
  const config::Section s(doc, "", nullptr);
  const config::NumberSpec spec{"", -10, 10, false, "test"};
  EXPECT_EQ(read_per_node(s, "one", 3, spec, std::nullopt), (std::vector<double>{2, 2, 2}));
  EXPECT_EQ(read_per_node(s, "three", 3, spec, std::nullopt), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(read_per_node(s, "absent", 2, spec, 0.5), (std::vector<double>{0.5, 0.5}));
  EXPECT_THROW(read_per_node(s, "two", 3, spec, std::nullopt), config::ConfigError);
  EXPECT_THROW(read_per_node(s, "absent", 2, spec, std::nullopt), config::ConfigError);
}

}  // namespace
}  // namespace csc::control

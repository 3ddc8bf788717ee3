// The two-link arm of Eq 8.1–8.4 (model/two_link_arm.hpp) against things computed here from
// the arm's Lagrangian alone: the inertia matrix from the point-mass kinetic energy, the
// Coriolis matrix from the Christoffel symbols of M (numerical derivatives), gravity from the
// potential, the skew symmetry of Ṁ − 2C (which the printed C21 sign of Eq 8.3 violates), and
// energy conservation of the free arm through the simulated device. Also the
// two_link_arm_sim and constant_force_nd devices built from YAML.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "config/section.hpp"
#include "config/value.hpp"
#include "device/registry.hpp"
#include "device/sims/constant_force_nd.hpp"
#include "device/sims/two_link_arm_sim.hpp"
#include "model/two_link_arm.hpp"

using namespace csc;
using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

namespace {

const model::TwoLinkArmParams kArm{2.0, 1.3, 1.0, 0.7, 9.81};  // l1 ≠ l2, m1 ≠ m2: every term visible

// Positions of the two point masses (angles from the downward vertical).
std::array<Vec2, 2> mass_positions(const model::TwoLinkArmParams& p, const Vec2& q) {
  const Vec2 r1(p.l1_m * std::sin(q(0)), -p.l1_m * std::cos(q(0)));
  const Vec2 r2 = r1 + Vec2(p.l2_m * std::sin(q(0) + q(1)), -p.l2_m * std::cos(q(0) + q(1)));
  return {r1, r2};
}

// Kinetic energy from the mass velocities (finite differences of the positions along q').
double kinetic(const model::TwoLinkArmParams& p, const Vec2& q, const Vec2& qd) {
  const double h = 1e-6;
  const auto a = mass_positions(p, q + h * qd), b = mass_positions(p, q - h * qd);
  const Vec2 v1 = (a[0] - b[0]) / (2 * h), v2 = (a[1] - b[1]) / (2 * h);
  return 0.5 * p.m1_kg * v1.squaredNorm() + 0.5 * p.m2_kg * v2.squaredNorm();
}

double potential(const model::TwoLinkArmParams& p, const Vec2& q) {
  const auto r = mass_positions(p, q);
  return p.g_m_s2 * (p.m1_kg * r[0](1) + p.m2_kg * r[1](1));
}

// Coriolis matrix from the Christoffel symbols of M: C_ij = Σ_k c_ijk q'_k,
// c_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i).
Mat2 christoffel_coriolis(const model::TwoLinkArmModel& m, const Vec2& q, const Vec2& qd) {
  const double h = 1e-6;
  std::array<Mat2, 2> dM;
  for (int k = 0; k < 2; ++k) {
    const Vec2 e = Vec2::Unit(k) * h;
    dM[static_cast<std::size_t>(k)] = (m.inertia(q + e) - m.inertia(q - e)) / (2 * h);
  }
  Mat2 C = Mat2::Zero();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k)
        C(i, j) += 0.5 * (dM[static_cast<std::size_t>(k)](i, j) + dM[static_cast<std::size_t>(j)](i, k) -
                          dM[static_cast<std::size_t>(i)](j, k)) * qd(k);
  return C;
}

std::vector<std::pair<Vec2, Vec2>> random_states(int n) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::vector<std::pair<Vec2, Vec2>> s;
  for (int i = 0; i < n; ++i) s.push_back({Vec2(u(rng), u(rng)), Vec2(u(rng), u(rng))});
  return s;
}

struct Made {
  config::Value doc;
  std::unique_ptr<device::Device> dev;
};

Made make(device::DeviceRegistry& reg, const std::string& yaml, bool check_keys = true) {
  Made m;
  m.doc = config::parse_text(yaml, "dev.yaml");
  config::Section root(m.doc, "", nullptr);
  device::DeviceContext ctx;
  ctx.period_ns = 1'000'000;
  m.dev = reg.create(root.section("device"), ctx);
  if (check_keys) config::check_unknown_keys(m.doc);
  return m;
}

device::DeviceRegistry& registry() {
  static device::DeviceRegistry r;
  static const bool once = [] {
    device::register_two_link_arm_sim(r);
    device::register_constant_force_nd(r);
    return true;
  }();
  (void)once;
  return r;
}

}  // namespace

TEST(TwoLinkArm, InertiaIsTheKineticEnergyOfThePointMasses) {
  const model::TwoLinkArmModel m(kArm);
  for (const auto& [q, qd] : random_states(20)) {
    EXPECT_NEAR(0.5 * qd.dot(m.inertia(q) * qd), kinetic(kArm, q, qd), 1e-6 * (1 + qd.squaredNorm()));
    const Mat2 M = m.inertia(q);
    EXPECT_DOUBLE_EQ(M(0, 1), M(1, 0));
    EXPECT_GT(M.determinant(), 0.0);
    EXPECT_GT(M(0, 0), 0.0);
  }
  // Eq (8.2) with l1 = l2 = l, as printed.
  const model::TwoLinkArmParams eq{2.0, 2.0, 1.0, 1.0, 9.81};
  const Vec2 q(0.3, 0.8);
  const Mat2 M = model::TwoLinkArmModel(eq).inertia(q);
  const double m2 = 2, m1 = 2, l = 1, c = std::cos(0.8);
  EXPECT_NEAR(M(0, 0), m2 * l * l + (m1 + m2) * l * l + 2 * m2 * l * l * c, 1e-12);
  EXPECT_NEAR(M(0, 1), m2 * l * l + m2 * l * l * c, 1e-12);
  EXPECT_NEAR(M(1, 1), m2 * l * l, 1e-12);
}

TEST(TwoLinkArm, GravityIsTheGradientOfThePotential) {
  const model::TwoLinkArmModel m(kArm);
  const double h = 1e-6;
  for (const auto& [q, qd] : random_states(20)) {
    (void)qd;
    for (int k = 0; k < 2; ++k) {
      const Vec2 e = Vec2::Unit(k) * h;
      EXPECT_NEAR(m.gravity(q)(k), (potential(kArm, q + e) - potential(kArm, q - e)) / (2 * h), 1e-6);
    }
  }
}

TEST(TwoLinkArm, CoriolisMatchesTheChristoffelSymbolsAndMdotMinus2CIsSkew) {
  const model::TwoLinkArmModel m(kArm);
  for (const auto& [q, qd] : random_states(30)) {
    const Mat2 C = m.coriolis(q, qd);
    // C q' is the Coriolis/centrifugal torque of the Lagrangian (C itself may differ by a
    // matrix annihilating q'; the Christoffel choice is the one Eq 8.3 makes).
    EXPECT_LT((C - christoffel_coriolis(m, q, qd)).cwiseAbs().maxCoeff(), 1e-6);
    // Ṁ along q' (numerically) and the model's inertia_rate.
    const double h = 1e-6;
    const Mat2 Md_num = (m.inertia(q + h * qd) - m.inertia(q - h * qd)) / (2 * h);
    EXPECT_LT((m.inertia_rate(q, qd) - Md_num).cwiseAbs().maxCoeff(), 1e-6);
    const Mat2 N = Md_num - 2 * C;
    EXPECT_LT((N + N.transpose()).cwiseAbs().maxCoeff(), 1e-6) << "Ṁ − 2C is not skew-symmetric";
  }
}

TEST(TwoLinkArm, ThePrintedC21SignBreaksTheSkewSymmetry) {
  // Eq (8.3) as printed: C21 = −q1' m2 l² sin q2. Ṁ − 2C is then not skew-symmetric.
  const model::TwoLinkArmParams eq{2.0, 2.0, 1.0, 1.0, 9.81};
  const model::TwoLinkArmModel m(eq);
  const Vec2 q(0.2, 0.9), qd(1.1, -0.4);
  Mat2 printed = m.coriolis(q, qd);
  printed(1, 0) = -qd(0) * eq.m2_kg * eq.l1_m * eq.l1_m * std::sin(q(1));
  const Mat2 N = m.inertia_rate(q, qd) - 2 * printed;
  EXPECT_GT((N + N.transpose()).cwiseAbs().maxCoeff(), 1.0);
  const Mat2 ours = m.inertia_rate(q, qd) - 2 * m.coriolis(q, qd);
  EXPECT_LT((ours + ours.transpose()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(TwoLinkArm, FreeArmConservesEnergyThroughTheDevice) {
  // No torque, no environment, released from a raised pose: the RK4 device keeps the energy.
  Made d = make(registry(), R"(device:
  type: two_link_arm_sim
  arm: {m1_kg: 2, m2_kg: 1.3, l1_m: 1, l2_m: 0.7}
  initial: [1.2, -0.5, 0, 0.3]
  step_s: 0.001
)");
  auto& arm = dynamic_cast<device::TwoLinkArmSim&>(*d.dev);
  arm.start(0);
  const model::TwoLinkArmModel m(kArm);
  device::DeviceState st;
  arm.read(0, st);
  const double E0 = m.energy(Vec2(st.position[0], st.position[1]), Vec2(st.velocity[0], st.velocity[1]));
  const double zero[2] = {0, 0};
  double max_motion = 0;
  for (int k = 1; k <= 5000; ++k) {
    arm.write(k * 1'000'000LL, zero);
    arm.read(k * 1'000'000LL, st);
    max_motion = std::max(max_motion, std::abs(st.position[0] - 1.2));
  }
  const double E1 = m.energy(Vec2(st.position[0], st.position[1]), Vec2(st.velocity[0], st.velocity[1]));
  EXPECT_GT(max_motion, 0.5);  // it really swung
  EXPECT_NEAR(E1, E0, 1e-6 * std::abs(E0));
  EXPECT_EQ(arm.steps_taken(), 5000u);
}

TEST(TwoLinkArm, DeviceAppliesTorqueMinusEnvironmentAndReportsTheContactTorque) {
  Made d = make(registry(), R"(device:
  type: two_link_arm_sim
  arm: {m1_kg: 2, m2_kg: 2, l1_m: 1}
  initial: [0.1, -0.2, 0.3, 0.4]
  environment: {type: spring_damper, k_e: [10, 20], b_e: 0.5}
  torque_limit_Nm: [50, 5]
)");
  auto& arm = dynamic_cast<device::TwoLinkArmSim&>(*d.dev);
  const auto& info = arm.info();
  EXPECT_EQ(info.dof, 2);
  EXPECT_EQ(info.type, "two_link_arm_sim");
  EXPECT_TRUE(info.has_force_sensor);
  EXPECT_DOUBLE_EQ(info.command_limit[0], 50);
  EXPECT_DOUBLE_EQ(info.command_limit[1], 5);
  EXPECT_DOUBLE_EQ(arm.params().arm.l2_m, 1.0);  // defaults to l1_m
  arm.start(0);
  device::DeviceState st;
  arm.read(0, st);
  EXPECT_NEAR(st.force[0], 10 * 0.1 + 0.5 * 0.3, 1e-12);
  EXPECT_NEAR(st.force[1], 20 * -0.2 + 0.5 * 0.4, 1e-12);
  // One step under τ = (3, 9 → saturated at 5) against an RK4 step of Eq 8.1 written here.
  const double tau[2] = {3.0, 9.0};
  arm.write(0, tau);
  arm.read(1'000'000, st);
  EXPECT_EQ(arm.saturated_commands(), 1u);
  const model::TwoLinkArmModel m({2, 2, 1, 1, 9.81});
  auto f = [&](const Eigen::Vector4d& x) {
    const Vec2 q = x.head<2>(), qd = x.tail<2>();
    const Vec2 Fe(10 * q(0) + 0.5 * qd(0), 20 * q(1) + 0.5 * qd(1));
    const Vec2 qdd = m.inertia(q).inverse() * (Vec2(3.0, 5.0) - Fe - m.coriolis(q, qd) * qd - m.gravity(q));
    Eigen::Vector4d dx;
    dx << qd, qdd;
    return dx;
  };
  Eigen::Vector4d x(0.1, -0.2, 0.3, 0.4);
  const double h = 1e-3;
  const Eigen::Vector4d k1 = f(x), k2 = f(x + h / 2 * k1), k3 = f(x + h / 2 * k2), k4 = f(x + h * k3);
  x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(st.position[static_cast<std::size_t>(j)], x(j), 1e-12);
    EXPECT_NEAR(st.velocity[static_cast<std::size_t>(j)], x(2 + j), 1e-12);
  }
}

TEST(TwoLinkArm, BadDeviceKeysAreReportedWithTheirPath) {
  auto msg = [](const std::string& yaml) -> std::string {
    try {
      make(registry(), yaml);
    } catch (const config::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(msg("device: {type: two_link_arm_sim, arm: {m1_kg: 0, m2_kg: 1, l1_m: 1}}").find("device.arm.m1_kg"),
            std::string::npos);
  EXPECT_NE(msg("device: {type: two_link_arm_sim, arm: {m1_kg: 1, m2_kg: 1, l1_m: 1}, initial: [0, 0]}").find("device.initial"),
            std::string::npos);
  EXPECT_NE(msg("device: {type: two_link_arm_sim, arm: {m1_kg: 1, m2_kg: 1, l1_m: 1}, environment: {type: spring_damper}}")
                .find("k_e"),
            std::string::npos);
  EXPECT_NE(msg("device: {type: two_link_arm_sim, arm: {m1_kg: 1, m2_kg: 1, l1_m: 1}, environment: {type: spring_damper, "
                "k_e: [1, 2, 3]}}")
                .find("device.environment.k_e"),
            std::string::npos);
  EXPECT_NE(msg("device: {type: two_link_arm_sim, arm: {m1_kg: 1, m2_kg: 1, l1_m: 1}, mass: 3}").find("mass"),
            std::string::npos);
}

TEST(ConstantForceNd, ForcePerJointFromConstantsOrProfiles) {
  Made c = make(registry(), "device: {type: constant_force_nd, force_N: [1.0, -0.5, 2]}");
  EXPECT_EQ(c.dev->info().dof, 3);
  EXPECT_TRUE(c.dev->info().has_force_sensor);
  c.dev->start(0);
  device::DeviceState st;
  c.dev->read(5'000'000, st);
  EXPECT_DOUBLE_EQ(st.force[0], 1.0);
  EXPECT_DOUBLE_EQ(st.force[1], -0.5);
  EXPECT_DOUBLE_EQ(st.force[2], 2.0);

  Made p = make(registry(), R"(device:
  type: constant_force_nd
  profiles:
    - {type: step, before_N: 0, after_N: 1, at_s: 0.5}
    - {type: ramp, from_N: 0, to_N: 2, start_s: 0, duration_s: 1}
)");
  EXPECT_EQ(p.dev->info().dof, 2);
  p.dev->start(0);
  p.dev->read(250'000'000, st);
  EXPECT_DOUBLE_EQ(st.force[0], 0.0);
  EXPECT_NEAR(st.force[1], 0.5, 1e-9);
  p.dev->read(750'000'000, st);
  EXPECT_DOUBLE_EQ(st.force[0], 1.0);
  EXPECT_NEAR(st.force[1], 1.5, 1e-9);
  const double cmd[2] = {0.3, -0.2};
  p.dev->write(750'000'000, cmd);  // accepted (recorded), rendered nowhere

  EXPECT_THROW(make(registry(), "device: {type: constant_force_nd}"), config::ConfigError);
  EXPECT_THROW(make(registry(), "device: {type: constant_force_nd, force_N: [1], profiles: [{type: constant, force_N: 1}]}"),
               config::ConfigError);
  EXPECT_THROW(make(registry(), "device: {type: constant_force_nd, force_N: [1, 2, 3, 4, 5, 6, 7, 8, 9]}"),
               config::ConfigError);
}

// The RBFNN tele-controller baseline (rbfnn, thesis Sec 3.3, Eq 3.25/3.26, Fig 3.6): the law
// against Eq (3.25) evaluated by hand, the runtime trajectory of config/ch3_rbfnn_compare.yaml
// (nonlinear delayed teleoperator of Eq 3.20/3.22) against an independent RK4 /
// method-of-steps implementation of Eq (3.25)/(3.26) written here, failing for a perturbed
// gain, adaptation rate or delay, tracking-error convergence, and Fig 3.6's claim that the
// observer-based SC (config/ch3_sim.yaml) has the better transient.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <vector>

#include "config/value.hpp"
#include "control/architectures/rbfnn.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/method_of_steps.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

// Eq (3.26) and the Ch 3 set-up (Eq 3.22, Table 3.1), typed in here.
struct Params {
  double l_m = 15, k_m = 15, eta_m = 0.25, delta_m = 0.05;
  double l_s = 15, k_s = 15, eta_s = 0.25, delta_s = 0.05;
  double phi = 0.05, width = 0.5;
  double centres[5] = {-1, -0.5, 0, 0.5, 1};
  double M_r = 1, C_r = 4, G_r = 4;
  double T = 0.2, F = 0.5;
  double am1 = 1.0, am2 = 7.1429, bm = 0.2656, as1 = 0.5, as2 = 6.25, bs = 0.2729, k_e = 20, b_e = 0.1;
};

double gauss(const Params& P, int j, double x1, double x2) {
  const double c = P.centres[j];
  return std::exp(-((x1 - c) * (x1 - c) + (x2 - c) * (x2 - c)) / (2 * P.width * P.width));
}
double sat(double v) { return std::max(-1.0, std::min(1.0, v)); }


// z = [x_m1, x_m2, x_r, v_r, W_m (5), x_s1, x_s2, x_d, v_d, W_s (5)]. Eq (3.25) per side with
// e = reference − x1, s = ė + k e, u = l s + Ŵᵀh + η sat(s/φ) − τ, Ŵ' = s h / δ; master
// reference M x_r'' + C x_r' + G x_r = F_m, slave reference M x_d'' + C x_d' + G x_d =
// G x_m1(t − T); τ_m = 0, τ_s = −F_e (cancelled), so the slave plant sees u_s − F_e = the rest.
std::vector<Eigen::VectorXd> reference(const Params& P, double h, double t_end) {
  auto f = [&](double, const Eigen::VectorXd& z, const Eigen::VectorXd& zd) {
    Eigen::VectorXd dz = Eigen::VectorXd::Zero(20);
    auto side = [&](int o, double l, double k, double eta, double delta, double input, double& u) {
      const double x1 = z(o), x2 = z(o + 1), xr = z(o + 2), vr = z(o + 3);
      const double s = (vr - x2) + k * (xr - x1);
      double wh = 0;
      for (int j = 0; j < 5; ++j) {
        const double hj = gauss(P, j, x1, x2);
        wh += z(o + 4 + j) * hj;
        dz(o + 4 + j) = s * hj / delta;
      }
      u = l * s + wh + eta * sat(s / P.phi);
      dz(o + 2) = vr;
      dz(o + 3) = (input - P.C_r * vr - P.G_r * xr) / P.M_r;
    };
    double um = 0, us_net = 0;
    side(0, P.l_m, P.k_m, P.eta_m, P.delta_m, P.F, um);
    side(9, P.l_s, P.k_s, P.eta_s, P.delta_s, P.G_r * zd(0), us_net);
    dz(0) = z(1);
    dz(1) = -P.am1 * std::sin(z(0)) - P.am2 * z(1) + P.bm * um;
    dz(9) = z(10);
    dz(10) = -P.as1 * std::sin(z(9)) - P.as2 * z(10) + P.bs * us_net;  // u_s − F_e with u_s ∋ +F_e
    return dz;
  };
  return test::method_of_steps(f, Eigen::VectorXd::Zero(20), P.T, h, t_end);
}

struct SimRun {
  runtime::Recording master, slave;
  std::unique_ptr<runtime::Trial> trial;
};

SimRun simulate(const std::string& config, const std::vector<std::string>& overrides, const test::TempDir& dir) {
  SimRun r;
  r.trial = runtime::load_trial(test::source_path(config), overrides);
  const auto res = runtime::simulate(*r.trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  r.master = runtime::read_recording(dir / "master.csv");
  r.slave = runtime::read_recording(dir / "slave.csv");
  return r;
}

double wnorm(const Eigen::VectorXd& z, int o) { return z.segment(o, 5).norm(); }

/// Mismatches of x_m1, x_s1, ‖Ŵ_m‖, ‖Ŵ_s‖ at fixed times, each against tol × its peak.
int compare(const SimRun& r, const std::vector<Eigen::VectorXd>& ref, double h, double tol, bool report) {
  auto val = [](const Eigen::VectorXd& z, int k) { return k == 0 ? z(0) : k == 1 ? z(9) : k == 2 ? wnorm(z, 4) : wnorm(z, 13); };
  const char* names[] = {"x_m1", "x_s1", "W_m_hat", "W_s_hat"};
  const runtime::Recording* rec[] = {&r.master, &r.slave, &r.master, &r.slave};
  double peak[4] = {0, 0, 0, 0};
  for (const auto& z : ref)
    for (int k = 0; k < 4; ++k) peak[k] = std::max(peak[k], std::abs(val(z, k)));
  int bad = 0;
  for (double t : {0.3, 0.6, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 9.9}) {
    const auto& z = ref[static_cast<std::size_t>(std::llround(t / h))];
    for (int k = 0; k < 4; ++k) {
      const double got = rec[k]->at(names[k], t);
      if (!(std::abs(got - val(z, k)) <= tol * peak[k])) {
        ++bad;
        if (report) ADD_FAILURE() << "t=" << t << " " << names[k] << ": " << got << " vs " << val(z, k);
      }
    }
  }
  return bad;
}

}  // namespace

TEST(RbfnnLaw, EvaluatesEq325) {
  auto t = runtime::load_trial(test::source_path("config/ch3_rbfnn_compare.yaml"), {});
  const auto& a = dynamic_cast<const control::RbfnnArchitecture&>(*t->arch);
  const control::RbfnnLaw& L = a.params().master;
  const Params P;
  const double x1 = 0.3, x2 = -0.2, xr = 0.35, vr = 0.1, tau = 0.7;
  const double W[5] = {0.4, -1.2, 0.8, 2.0, -0.5};
  const double s = (vr - x2) + 15 * (xr - x1);
  double wh = 0;
  for (int j = 0; j < 5; ++j) wh += W[j] * gauss(P, j, x1, x2);
  const double want = 15 * s + wh + 0.25 * sat(s / 0.05) - tau;
  EXPECT_NEAR(L.surface(x1, x2, xr, vr), s, 1e-12);
  EXPECT_NEAR(L.input(x1, x2, xr, vr, W, tau), want, 1e-12);
  // Inside the boundary layer the switching term is linear.
  EXPECT_NEAR(L.input(x1, x2, x1 + 0.001, x2, W, 0.0) - L.input(x1, x2, x1, x2, W, 0.0),
              15 * 15 * 0.001 + 0.25 * 15 * 0.001 / 0.05, 1e-9);
  double dW[5];
  L.weight_rate(x1, x2, s, dW);
  for (int j = 0; j < 5; ++j) EXPECT_NEAR(dW[j], s * gauss(P, j, x1, x2) / 0.05, 1e-12);
}

TEST(RbfnnSim, TrajectoryMatchesAnIndependentEq325ImplementationAndFailsWhenPerturbed) {
  test::TempDir dir("rbfnn");
  const SimRun r = simulate("config/ch3_rbfnn_compare.yaml", {}, dir);
  const double h = 5e-4;
  const Params P;
  const auto ref = reference(P, h, 10.0);
  EXPECT_EQ(compare(r, ref, h, 1e-2, true), 0);
  Params q = P;
  q.T = 0.25;
  EXPECT_GT(compare(r, reference(q, h, 10.0), h, 1e-2, false), 3);
  q = P;
  q.l_s = 12;
  EXPECT_GT(compare(r, reference(q, h, 10.0), h, 1e-2, false), 3);
  q = P;
  q.delta_m = 0.07;
  EXPECT_GT(compare(r, reference(q, h, 10.0), h, 1e-2, false), 3);
  // The delayed master state arrives 0.2 s late.
  EXPECT_NEAR(r.slave.final_mean("master_state_delay_ms", 1.0), 200.0, 1e-6);
}

TEST(RbfnnSim, TrackingErrorsConvergeAndTheWeightsAdapt) {
  test::TempDir dir("rbfnnc");
  const SimRun r = simulate("config/ch3_rbfnn_compare.yaml", {}, dir);
  // The master follows its trajectory creator to F_m / G_r = 0.125 rad, the slave the delayed
  // master: Ŵ' = s h / δ integrates s, so both errors vanish at rest.
  const double xm = r.master.final_mean("x_m1", 0.5), xs = r.slave.final_mean("x_s1", 0.5);
  EXPECT_NEAR(xm, 0.5 / 4, 1e-3 * 0.125);
  EXPECT_NEAR(xs, xm, 1e-3 * xm);
  EXPECT_LT(std::abs(r.master.final_mean("e_m", 0.5)), 1e-4 * xm);
  EXPECT_LT(std::abs(r.slave.final_mean("e_x1", 0.5)), 1e-3 * xm);
  EXPECT_GT(r.master.final_mean("W_m_hat", 0.5), 0.05);  // the networks compensate the plants
  EXPECT_GT(r.slave.final_mean("W_s_hat", 0.5), 0.05);
  // With the adaptation switched off (δ → huge) the master no longer reaches its reference.
  test::TempDir dir2("rbfnnc2");
  const SimRun r2 = simulate("config/ch3_rbfnn_compare.yaml", {"design.master.delta=1e6"}, dir2);
  EXPECT_GT(std::abs(r2.master.final_mean("e_m", 0.5)), 1e-2 * xm);
}

TEST(RbfnnSim, Fig36TheObserverBasedScHasTheBetterTransient) {
  // Fig 3.6: the proposed scheme (config/ch3_sim.yaml) and the RBFNN on the same delayed
  // nonlinear teleoperator; the peak master–slave error relative to the final position is
  // smaller for the proposed scheme.
  test::TempDir d1("rbfnnf1"), d2("rbfnnf2");
  const SimRun rb = simulate("config/ch3_rbfnn_compare.yaml", {}, d1);
  const SimRun sc = simulate("config/ch3_sim.yaml", {}, d2);
  auto rel_peak = [](const SimRun& r) {
    double peak = 0;
    for (double t = 0; t < 10.0; t += 0.01) peak = std::max(peak, std::abs(r.master.at("x_m1", t) - r.slave.at("x_s1", t)));
    return peak / r.master.final_mean("x_m1", 0.5);
  };
  const double e_rb = rel_peak(rb), e_sc = rel_peak(sc);
  EXPECT_GT(e_rb, 2.0 * e_sc) << e_rb << " vs " << e_sc;
}

TEST(RbfnnTrial, ConfigErrorsNameTheKey) {
  const std::string f = test::source_path("config/ch3_rbfnn_compare.yaml");
  auto expect_key = [&](const std::vector<std::string>& ov, const std::string& key) {
    try {
      runtime::load_trial(f, ov);
      ADD_FAILURE() << "no error for " << ov[0];
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
    }
  };
  expect_key({"design.network.width=0"}, "design.network.width");
  expect_key({"design.master.delta=0"}, "design.master.delta");
  expect_key({"design.trajectory.M_r=-1"}, "design.trajectory.M_r");
}

// State convergence with extended state observers (sc_eso, thesis Ch 3): the 5n + 3 design
// conditions against the published Eq (3.24) gains (controller and observers), the observer
// error dynamics checked independently, the runtime trajectory of the nonlinear, delayed
// teleoperator (plants Eq 3.20/3.22, design model Eq 3.21) against an independent RK4 /
// method-of-steps solution written here, the observers' disturbance estimates against the
// lumped disturbance computed from the recorded states and inputs (nominal ≠ actual plants),
// an injected external disturbance, and failures for a perturbed gain and a wrong delay.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <vector>

#include "config/value.hpp"
#include "control/architectures/sc_eso.hpp"
#include "design/eso_gains.hpp"
#include "design/sc_eso.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"
#include "support/method_of_steps.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {

bool close_printed(double computed, double printed) {
  const double d = std::abs(computed - printed);
  return d <= 1e-3 * std::abs(printed) || (std::abs(printed) < 1e-2 && d <= 1e-3);
}

Eigen::VectorXd vec(const YAML::Node& n) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(n.size()));
  for (std::size_t i = 0; i < n.size(); ++i) v(static_cast<Eigen::Index>(i)) = n[i].as<double>();
  return v;
}

// gains.yaml case eq3.24: design model Eq (3.21), observer polynomial s³ + 90 s² + 2700 s + 27000
// (printed as [90, 2700, 27000], descending without the leading 1).
design::ScEsoParams eq324_params() {
  const YAML::Node p = test::reference_case("eq3.24")["params"];
  design::ScEsoParams P;
  P.sc.master.a = Eigen::Vector2d(0, 0);
  P.sc.master.b = 1.0;
  P.sc.slave = P.sc.master;
  P.sc.k_e = p["k_e"].as<double>();
  P.sc.b_e = p["b_e"].as<double>();
  P.sc.k_f = p["k_f"].as<double>();
  P.sc.T = p["T"].as<double>();
  P.sc.p = vec(p["p"]);
  P.sc.q = vec(p["q"]);
  const Eigen::VectorXd w = vec(p["observer_poly"]);  // [c2, c1, c0]
  P.master_observer = Eigen::Vector3d(w(2), w(1), w(0));  // ascending
  P.slave_observer = P.master_observer;
  return P;
}

// ---- the Ch 3 teleoperator, solved independently -------------------------------------------

struct Ch3Plant {
  double a1, a2, b;  // x2' = −a1 sin x1 − a2 x2 + b u_net   (Eq 3.20/3.22)
};
constexpr Ch3Plant kMaster{1.0, 7.1429, 0.2656}, kSlave{0.5, 6.25, 0.2729};
constexpr double kKe = 20.0, kBe = 0.1, kF = 0.5;

/// y' = f(t, y, y(t − T)) by RK4 with step h, zero history; delayed values linearly
/// interpolated on the stored grid.

struct Gains {
  double G2;
  Eigen::Vector2d K_m, K_s, R_s, R_m;
  Eigen::Vector3d L_m, L_s;
};

/// z = [x_m1, x_m2, x̂_m1, x̂_m2, d̂_m, x_s1, x_s2, x̂_s1, x̂_s2, d̂_s]: Eq (3.12)/(3.13) on the
/// observers of Eq (3.9) (A_e of Eq 3.21, y = x_1), the slave observer fed u_s − F_e, the
/// nonlinear plants, constant F_m from t = 0 (F_m(t − T) = 0 before T), extra disturbance
/// `d_s_ext` on the slave's x2' from t ≥ t_ext.
std::vector<Eigen::VectorXd> reference(const Gains& g, double T, double h, double t_end, double d_s_ext = 0,
                                       double t_ext = 1e9) {
  auto f = [&](double t, const Eigen::VectorXd& z, const Eigen::VectorXd& zd) {
    const double Fd = t - T >= 0 ? kF : 0.0;
    const double um = -z(4) + g.K_m(0) * z(2) + g.K_m(1) * z(3) + g.R_m(0) * zd(7) + g.R_m(1) * zd(8) + kF;
    const double us = -z(9) + g.K_s(0) * z(7) + g.K_s(1) * z(8) + g.R_s(0) * zd(2) + g.R_s(1) * zd(3) + g.G2 * Fd;
    const double Fe = kKe * z(5) + kBe * z(6);
    Eigen::VectorXd dz(10);
    dz(0) = z(1);
    dz(1) = -kMaster.a1 * std::sin(z(0)) - kMaster.a2 * z(1) + kMaster.b * um;
    const double em = z(0) - z(2);
    dz(2) = z(3) + g.L_m(0) * em;
    dz(3) = z(4) + um + g.L_m(1) * em;
    dz(4) = g.L_m(2) * em;
    dz(5) = z(6);
    dz(6) = -kSlave.a1 * std::sin(z(5)) - kSlave.a2 * z(6) + kSlave.b * (us - Fe) + (t >= t_ext ? d_s_ext : 0.0);
    const double es = z(5) - z(7);
    dz(7) = z(8) + g.L_s(0) * es;
    dz(8) = z(9) + (us - Fe) + g.L_s(1) * es;
    dz(9) = g.L_s(2) * es;
    return dz;
  };
  return test::method_of_steps(f, Eigen::VectorXd::Zero(10), T, h, t_end);
}

Gains gains_of(const control::ScEsoArchitecture& a) {
  const auto& G = a.gains();
  Gains g;
  g.G2 = G.sc.G2;
  g.K_m = G.sc.K_m;
  g.K_s = G.sc.K_s;
  g.R_s = G.sc.R_s;
  g.R_m = G.sc.R_m;
  g.L_m = G.L_me;
  g.L_s = G.L_se;
  return g;
}

struct SimRun {
  runtime::Recording master, slave, op;
  std::unique_ptr<runtime::Trial> trial;
  const control::ScEsoArchitecture& arch() const { return dynamic_cast<const control::ScEsoArchitecture&>(*trial->arch); }
};

SimRun simulate(const std::vector<std::string>& overrides, const test::TempDir& dir) {
  SimRun r;
  r.trial = runtime::load_trial(test::source_path("config/ch3_sim.yaml"), overrides);
  const auto res = runtime::simulate(*r.trial, {dir.path(), -1, 0});
  EXPECT_TRUE(res.faults.empty());
  r.master = runtime::read_recording(dir / "master.csv");
  r.slave = runtime::read_recording(dir / "slave.csv");
  r.op = runtime::read_recording(dir / "operator.csv");
  return r;
}

/// Mismatches (count) of x_m1, x_s1, d̂_m, d̂_s between the recordings and a reference, at
/// fixed times, each against `tol` × the signal's peak.
int compare(const SimRun& r, const std::vector<Eigen::VectorXd>& ref, double h, double tol, bool report) {
  const int idx[] = {0, 5, 4, 9};
  const char* names[] = {"x_m1", "x_s1", "d_m_hat", "d_s_hat"};
  const runtime::Recording* rec[] = {&r.master, &r.slave, &r.master, &r.slave};
  double peak[4] = {0, 0, 0, 0};
  for (const auto& z : ref)
    for (int k = 0; k < 4; ++k) peak[k] = std::max(peak[k], std::abs(z(idx[k])));
  int bad = 0;
  for (double t : {0.1, 0.3, 0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 9.9}) {
    const auto& z = ref[static_cast<std::size_t>(std::llround(t / h))];
    for (int k = 0; k < 4; ++k) {
      const double got = rec[k]->at(names[k], t);
      if (!(std::abs(got - z(idx[k])) <= tol * peak[k])) {
        ++bad;
        if (report) ADD_FAILURE() << "t=" << t << " " << names[k] << ": " << got << " vs " << z(idx[k]);
      }
    }
  }
  return bad;
}

}  // namespace

// ---- design --------------------------------------------------------------------------------

TEST(ScEsoDesign, ReproducesEq324ControllerAndObserverGains) {
  const design::ScEsoParams P = eq324_params();
  const design::ScEsoDesign D = design::design_sc_eso(P);
  const YAML::Node w = test::reference_case("eq3.24")["gains"];
  ASSERT_EQ(D.sc.regular.size(), 1u) << D.sc.search;  // unique: true
  EXPECT_TRUE(close_printed(D.sc.gains.G2, w["G2"].as<double>())) << D.sc.gains.G2;
  const std::pair<const Eigen::VectorXd*, const char*> rows[] = {
      {&D.sc.gains.K_m, "K_m"}, {&D.sc.gains.K_s, "K_s"}, {&D.sc.gains.R_s, "R_s"}, {&D.L_me, "L_me"}, {&D.L_se, "L_se"}};
  for (const auto& [got, key] : rows) {
    const Eigen::VectorXd want = vec(w[key]);
    ASSERT_EQ(got->size(), want.size()) << key;
    for (Eigen::Index i = 0; i < want.size(); ++i)
      EXPECT_TRUE(close_printed((*got)(i), want(i))) << key << i << ": " << (*got)(i) << " vs " << want(i);
  }
  // All 5n + 3 = 13 conditions hold at the solution.
  const Eigen::VectorXd res = design::sc_eso_conditions(P, D.gains());
  EXPECT_EQ(res.size(), 13);
  EXPECT_LT(res.cwiseAbs().maxCoeff(), 1e-9);
  // ... and a perturbed observer gain breaks them.
  design::ScEsoGains g = D.gains();
  g.L_se(1) *= 1.01;
  EXPECT_GT(design::sc_eso_conditions(P, g).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(ScEsoDesign, ObserverErrorDynamicsHaveTheDesignedPoles) {
  // Eq (3.11): e' = (A_e − L C_e) e. Built here from Eq (3.6)/(3.8) for a plant with a ≠ 0
  // (the observer of a nominal model that is not a double integrator) and checked by its
  // eigenvalues: (s + 20)(s + 30)(s + 40) = s³ + 90 s² + 2600 s + 24000.
  const design::EsoNominal m{Eigen::Vector2d(-1.0, -7.1429), 0.2656};
  const Eigen::Vector3d c(24000, 2600, 90);
  const Eigen::VectorXd L = design::eso_gains(m, c);
  Eigen::Matrix3d F;
  F << -L(0), 1, 0,                       //
      -1.0 - L(1), -7.1429, 1,            // x2' = a1 x1 + a2 x2 + d + b u
      -L(2), 0, 0;                        // d' = h
  Eigen::VectorXd ev = F.eigenvalues().real();
  std::sort(ev.data(), ev.data() + 3);
  EXPECT_NEAR(ev(0), -40, 1e-6);
  EXPECT_NEAR(ev(1), -30, 1e-6);
  EXPECT_NEAR(ev(2), -20, 1e-6);
  EXPECT_THROW(design::eso_gains(m, Eigen::Vector3d(24000, -2600, 90)), design::DesignError);  // not Hurwitz
  EXPECT_THROW(design::eso_gains(m, Eigen::Vector2d(1, 2)), design::DesignError);              // wrong degree
}

TEST(ScEsoDesign, TheTrialFileGivesTheEq324Gains) {
  auto t = runtime::load_trial(test::source_path("config/ch3_sim.yaml"), {});
  const auto& a = dynamic_cast<const control::ScEsoArchitecture&>(*t->arch);
  const design::ScEsoDesign D = design::design_sc_eso(eq324_params());
  EXPECT_LT((design::sc_pack(a.gains().sc) - design::sc_pack(D.sc.gains)).norm(), 1e-9);
  EXPECT_LT((a.gains().L_me - D.L_me).norm(), 1e-9);
  EXPECT_LT((a.gains().L_se - D.L_se).norm(), 1e-9);
  // The observers' poles can be given as roots as well: (s + 30)³.
  auto u = runtime::load_trial(test::source_path("config/ch3_sim.yaml"),
                               {"design.observer.master_poly=null", "design.observer.master_poles=[-30, -30, -30]"});
  EXPECT_EQ(t->fingerprint, u->fingerprint);
}

TEST(ScEsoTrial, ConfigErrorsNameTheKey) {
  const std::string f = test::source_path("config/ch3_sim.yaml");
  auto expect_key = [&](const std::vector<std::string>& ov, const std::string& key) {
    try {
      runtime::load_trial(f, ov);
      ADD_FAILURE() << "no error for " << ov[0];
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
    }
  };
  expect_key({"design.observer.master_poly=[1, 90, 2700]"}, "design.observer.master_poly");  // degree n, not n + 1
  expect_key({"design.observer.slave_input=guess"}, "design.observer.slave_input");
  expect_key({"design.analysis_plants.slave.a=[0, 0, 0]"}, "design.analysis_plants");
}

// ---- report --------------------------------------------------------------------------------

TEST(ScEsoReport, TaylorPolesOnTheDesignModelAreControllerAndObserverPolynomials) {
  // Without analysis plants the loop from the runtime laws and observers on the design model
  // has the Taylor poles p (−1.4792, −13.5208), q (−8, −8) and 2 × (s + 30)³.
  auto t = runtime::load_trial(test::source_path("config/ch3_sc_standard.yaml"),
                               {"trial.architecture=sc_eso", "design.master.a=[0, 0]", "design.master.b=1",
                                "design.slave.a=[0, 0]", "design.slave.b=1",
                                "design.observer={master_poles: [-30, -30, -30], slave_poles: [-30, -30, -30]}"});
  std::vector<double> re;
  for (const auto& z : t->report.taylor_poles) re.push_back(z.real());
  std::sort(re.begin(), re.end());
  ASSERT_EQ(re.size(), 10u);
  const double want[] = {-30, -30, -30, -30, -30, -30, -13.520797, -8, -8, -1.479202};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(re[static_cast<std::size_t>(i)], want[i], 0.05);  // triple roots: ~ε^(1/3)
  for (int i = 6; i < 10; ++i) EXPECT_NEAR(re[static_cast<std::size_t>(i)], want[i], 1e-3);
  EXPECT_EQ(t->report.delayed_verdict, "stable");
}

// ---- simulation ----------------------------------------------------------------------------

TEST(ScEsoSim, TrajectoryMatchesAnIndependentSolutionAndFailsWhenPerturbed) {
  test::TempDir dir("sceso");
  const SimRun r = simulate({}, dir);
  const Gains g = gains_of(r.arch());
  const double h = 5e-4;
  const auto ref = reference(g, 0.2, h, 10.0);
  EXPECT_EQ(compare(r, ref, h, 1e-2, true), 0);
  // The same comparison fails for a wrong delay and for a perturbed gain.
  EXPECT_GT(compare(r, reference(g, 0.25, h, 10.0), h, 1e-2, false), 3);
  Gains gp = g;
  gp.K_s(0) *= 1.05;
  EXPECT_GT(compare(r, reference(gp, 0.2, h, 10.0), h, 1e-2, false), 3);
  Gains go = g;
  go.L_s(2) *= 0.5;
  EXPECT_GT(compare(r, reference(go, 0.2, h, 10.0), h, 1e-2, false), 3);
}

TEST(ScEsoSim, DisturbanceEstimatesConvergeToTheLumpedDisturbance) {
  // Design model x2' = d + u (Eq 3.21); actual x2' = −a1 sin x1 − a2 x2 + b u_net (Eq 3.20):
  // d = −a1 sin x1 − a2 x2 + (b − 1) u_net, u_net = u_m (master), u_s − F_e (slave), computed
  // here from the recorded states and inputs. By Eq (3.11) the estimate is that disturbance
  // through the observer's error dynamics, d̂ = 27000/(s + 30)³ d for the design model
  // (A_e of Eq 3.21): checked tightly through three first-order lags run here, and loosely
  // (the observer's lag included) against d itself.
  test::TempDir dir("scesod");
  const SimRun r = simulate({}, dir);
  auto check = [&](const runtime::Recording& rec, const Ch3Plant& pl, char z, const std::string& unet) {
    const std::string Z(1, z);
    const auto& t = rec.data[static_cast<std::size_t>(rec.column("t_s"))];
    const auto& x1 = rec.data[static_cast<std::size_t>(rec.column("x_" + Z + "1"))];
    const auto& x2 = rec.data[static_cast<std::size_t>(rec.column("x_" + Z + "2"))];
    const auto& u = rec.data[static_cast<std::size_t>(rec.column(unet))];
    const auto& dh = rec.data[static_cast<std::size_t>(rec.column("d_" + Z + "_hat"))];
    ASSERT_GT(t.size(), 9000u);
    std::vector<double> d(t.size());
    double peak = 0;
    for (std::size_t k = 0; k < t.size(); ++k) {
      d[k] = -pl.a1 * std::sin(x1[k]) - pl.a2 * x2[k] + (pl.b - 1) * u[k];
      peak = std::max(peak, std::abs(d[k]));
    }
    ASSERT_GT(peak, 0.1) << z;  // nominal ≠ actual: a disturbance worth estimating
    // Three cascaded lags 30/(s + 30), exact for a piecewise-linear input.
    double f[3] = {0, 0, 0};
    int bad_filtered = 0, bad_raw = 0;
    for (std::size_t k = 1; k < t.size(); ++k) {
      const double h = t[k] - t[k - 1], a = std::exp(-30 * h);
      double in0 = d[k - 1], in1 = d[k];
      for (double& fi : f) {
        // y' = 30 (v − y), v linear from in0 to in1 over h.
        const double slope = (in1 - in0) / h;
        const double out = in1 - slope / 30 + (fi - in0 + slope / 30) * a;
        in0 = fi;
        in1 = out;
        fi = out;
      }
      if (t[k] >= 0.5 && !(std::abs(dh[k] - f[2]) <= 1e-2 * peak)) {
        if (bad_filtered++ < 3) ADD_FAILURE() << z << " t=" << t[k] << ": d_hat " << dh[k] << " vs filtered d " << f[2];
      }
      if (t[k] >= 2.0 && !(std::abs(dh[k] - d[k]) <= 3e-2 * peak)) {
        if (bad_raw++ < 3) ADD_FAILURE() << z << " t=" << t[k] << ": d_hat " << dh[k] << " vs d " << d[k];
      }
    }
    EXPECT_NEAR(rec.final_mean("d_" + Z + "_hat", 1.0), d.back(), 1e-3 * peak) << z;  // at rest: exact
    EXPECT_GT(std::abs(d.back()), 0.02) << z;
  };
  check(r.master, kMaster, 'm', "u_m");
  check(r.slave, kSlave, 's', "u_s_observer");
  // The estimated positions follow the measured ones.
  for (double t = 1.0; t < 10.0; t += 0.5) {
    EXPECT_NEAR(r.master.at("x_m1_hat", t), r.master.at("x_m1", t), 1e-4) << t;
    EXPECT_NEAR(r.slave.at("x_s1_hat", t), r.slave.at("x_s1", t), 1e-4) << t;
  }
}

TEST(ScEsoSim, AnInjectedDisturbanceIsEstimatedAndRejected) {
  // A step of 3 rad/s² on the slave's x2' at t = 2 s: d̂_s jumps by 3, the slave still
  // converges to the master, and the independent solution with the same step agrees.
  test::TempDir dir("scesox");
  const SimRun r = simulate({"nodes.slave.device.disturbance={type: step, value: 3, at_s: 2}"}, dir);
  test::TempDir dir0("scesox0");
  const SimRun r0 = simulate({}, dir0);
  const double jump = r.slave.final_mean("d_s_hat", 1.0) - r0.slave.final_mean("d_s_hat", 1.0);
  // The slave moves little, so the lumped disturbance changes by the step plus the small
  // change of the (b_s − 1) u_net term; compare with the recorded quantities.
  const double du = r.slave.final_mean("u_s_observer", 1.0) - r0.slave.final_mean("u_s_observer", 1.0);
  EXPECT_NEAR(jump, 3.0 + (kSlave.b - 1) * du, 1e-3 * 3.0);
  EXPECT_GT(std::abs(jump), 2.0);
  const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
  EXPECT_NEAR(xs, xm, 1e-3 * xm);
  const Gains g = gains_of(r.arch());
  const double h = 5e-4;
  EXPECT_EQ(compare(r, reference(g, 0.2, h, 10.0, 3.0, 2.0), h, 1e-2, true), 0);
  EXPECT_GT(compare(r, reference(g, 0.2, h, 10.0), h, 1e-2, false), 2);  // without the step: differs
}

TEST(ScEsoSim, SlaveConvergesToMasterAndTheEnvironmentForceIsReflected) {
  test::TempDir dir("scesoss");
  const SimRun r = simulate({}, dir);
  const double xm = r.master.final_mean("x_m1", 1.0), xs = r.slave.final_mean("x_s1", 1.0);
  EXPECT_GT(xm, 1e-2);
  EXPECT_NEAR(xs, xm, 1e-3 * xm);
  // F_r = R_m x̂_s(t − T) = k_f (k_e x̂_s1 + b_e x̂_s2) → k_f F_e at rest (k_f = 1).
  const double F_r = r.master.final_mean("F_r", 1.0), F_e = r.slave.final_mean("F_e", 1.0);
  EXPECT_NEAR(F_r, F_e, 1e-3 * F_e);
  // The report's steady-state prediction (linearized actual plants) agrees with the run.
  double predicted = 0;
  for (const auto& q : r.trial->report.steady_state)
    if (q.name == "x_s1_per_N") predicted = q.value;
  EXPECT_NEAR(xs / kF, predicted, 2e-3 * predicted);
  EXPECT_EQ(r.trial->report.delayed_verdict, "stable");
  // The delayed estimated-state streams really arrive 0.2 s late.
  EXPECT_NEAR(r.slave.final_mean("master_state_delay_ms", 1.0), 200.0, 1e-6);
}

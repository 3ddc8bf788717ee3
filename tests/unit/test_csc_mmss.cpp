// Multi-master / single-slave CSC (thesis Ch 10): the 2k + 1 design conditions, the closed
// loop built independently here (full state, first-order Taylor delays), the k − 1 marginal
// modes, the report's "marginal" verdict, and a perturbed gain failing the conditions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <complex>
#include <cstdlib>
#include <new>

#include "control/architectures/csc_mmss.hpp"
#include "design/csc_bilateral.hpp"
#include "design/csc_mmss.hpp"
#include "design/delay_system.hpp"
#include "runtime/trial.hpp"
#include "support/reference.hpp"

using namespace csc;

// Counts heap allocations of this test binary (for the real-time laws' step()).
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
// The nothrow forms too (std::stable_sort's temporary buffer uses them): left to the runtime,
// ASan's would pair its own allocation with the free above (alloc-dealloc mismatch).
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace {

// Eq (10.13), q = 6 (not stated in Ch 10), λ = 1.
design::CscMmssParams ch10() {
  design::CscMmssParams P;
  P.masters.assign(3, model::JointModel{0.0, -7.1429, 0.2656});
  P.slave = {0.0, -6.25, 0.2729};
  P.lambda_m = Eigen::Vector3d(1, 1, 1);
  P.lambda_s = 1;
  P.alpha = Eigen::Vector3d(0.1, 0.5, 0.4);
  P.k_e = 10;
  P.g_m = Eigen::Vector3d(1, 1, 1);
  P.T_m = Eigen::Vector3d(0.1, 0.15, 0.2);
  P.T_s = Eigen::Vector3d(0.1, 0.15, 0.2);
  P.q = 6;
  return P;
}

// Unequal masters, unequal λ, weights not summing to one, asymmetric delays: nothing special.
design::CscMmssParams generic() {
  design::CscMmssParams P;
  P.masters = {{0.5, -3.0, 0.4}, {0.0, -7.0, 0.2}, {-1.0, -2.0, 0.9}, {0.0, -5.0, 0.3}};
  P.slave = {0.3, -4.0, 0.6};
  P.lambda_m = Eigen::Vector4d(1.0, 2.0, 0.5, 1.5);
  P.lambda_s = 1.3;
  P.alpha = Eigen::Vector4d(0.3, 0.2, 0.4, 0.2);
  P.k_e = 7;
  P.b_e = 0.2;
  P.g_m = Eigen::Vector4d(0.5, 1.0, 0.3, 0.8);
  P.T_m = Eigen::Vector4d(0.05, 0.02, 0.0, 0.04);
  P.T_s = Eigen::Vector4d(0.03, 0.06, 0.01, 0.0);
  P.q = 4;
  return P;
}

// The full-state loop written out from Eq (10.1)–(10.3) here, independently of the
// architecture's probing: x = (x_m1^1, x_m2^1, …, x_s1, x_s2).
struct TestLoop {
  design::DelaySystem sys;
  Eigen::MatrixXd B;
};
TestLoop test_loop(const design::CscMmssParams& P, const design::CscMmssGains& g) {
  const int k = P.k(), n = 2 * k + 2, s = 2 * k;
  TestLoop L;
  L.sys.A0 = Eigen::MatrixXd::Zero(n, n);
  L.B = Eigen::MatrixXd::Zero(n, k);
  const double bs = P.slave.b, lam_s = P.lambda_s;
  // Slave: x'' = a1 x + a2 x' + b (u − k_e x − b_e x'), u cancels a1, a2 + λ and the
  // environment and adds k_s s_s/b: x'' = −λ x' + k_s (x' + λ x) + b Σ(…).
  L.sys.A0(s, s + 1) = 1;
  L.sys.A0(s + 1, s) = g.k_s * lam_s;
  L.sys.A0(s + 1, s + 1) = -lam_s + g.k_s;
  for (int j = 0; j < k; ++j) {
    const double bm = P.masters[static_cast<std::size_t>(j)].b, lam = P.lambda_m(j);
    const int r = 2 * j;
    L.sys.A0(r, r + 1) = 1;
    L.sys.A0(r + 1, r + 1) = -lam;  // x'' = −λ x' − b c s_s(t − T_m) + b F
    Eigen::MatrixXd Am = Eigen::MatrixXd::Zero(n, n);
    Am(r + 1, s) = -bm * g.g_m(j) * g.r_m(j) * lam_s;
    Am(r + 1, s + 1) = -bm * g.g_m(j) * g.r_m(j);
    L.sys.delayed.push_back({P.T_m(j), Am});
    Eigen::MatrixXd As = Eigen::MatrixXd::Zero(n, n);
    As(s + 1, r) = bs * g.r_s(j) * lam;
    As(s + 1, r + 1) = bs * g.r_s(j);
    L.sys.delayed.push_back({P.T_s(j), As});
    L.B(r + 1, j) = bm;
    L.B(s + 1, j) = bs * g.g_s(j);
  }
  return L;
}

// The composite error s_e = s_s − Σ α_j s_m^j as a functional of the full state.
Eigen::RowVectorXd error_functional(const design::CscMmssParams& P) {
  const int k = P.k();
  Eigen::RowVectorXd l = Eigen::RowVectorXd::Zero(2 * k + 2);
  for (int j = 0; j < k; ++j) {
    l(2 * j) = -P.alpha(j) * P.lambda_m(j);
    l(2 * j + 1) = -P.alpha(j);
  }
  l(2 * k) = P.lambda_s;
  l(2 * k + 1) = 1;
  return l;
}

int count_near(const Eigen::VectorXcd& ev, std::complex<double> z, double tol) {
  int c = 0;
  for (Eigen::Index i = 0; i < ev.size(); ++i)
    if (std::abs(ev(i) - z) < tol) ++c;
  return c;
}

// Taylor model of the test loop: (I + Σ τ A_k)⁻¹ (A0 + Σ A_k), written out here.
Eigen::MatrixXd taylor(const design::DelaySystem& s, Eigen::MatrixXd* E_out = nullptr) {
  const auto n = s.A0.rows();
  Eigen::MatrixXd E = Eigen::MatrixXd::Identity(n, n), A = s.A0;
  for (const auto& d : s.delayed) {
    E += d.tau * d.A;
    A += d.A;
  }
  if (E_out) *E_out = E;
  return E.fullPivLu().solve(A);
}

}  // namespace

TEST(CscMmss, ConditionsHoldForTheSolvedGains) {
  for (const auto& P : {ch10(), generic()}) {
    const design::CscMmssDesign D = design::design_csc_mmss(P);
    ASSERT_EQ(D.solutions.size(), 1u) << "the elimination says the root is unique";
    const auto& g = D.gains();
    EXPECT_LT(design::csc_mmss_residuals(P, g).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(D.elimination_gap, 1e-9);
    EXPECT_EQ(D.marginal_modes, P.k() - 1);
    // Independently of the design's matrices: with the test's full-state Taylor model M, the
    // composite error functional ℓ is a left eigenvector for −q (Eq 10.10/10.11) and the
    // operator forces do not enter it (Eq 10.12).
    const TestLoop L = test_loop(P, g);
    Eigen::MatrixXd E;
    const Eigen::MatrixXd M = taylor(L.sys, &E);
    const Eigen::MatrixXd Bt = E.fullPivLu().solve(L.B);
    const Eigen::RowVectorXd l = error_functional(P);
    EXPECT_LT((l * M + P.q * l).cwiseAbs().maxCoeff(), 1e-8 * std::max(1.0, M.cwiseAbs().maxCoeff()));
    EXPECT_LT((l * Bt).cwiseAbs().maxCoeff(), 1e-10);
  }
  // No published Ch 10 gains in our copy (Eq 10.14 is withheld); any case added to the
  // reference file for this architecture is checked here.
  for (const auto& c : test::reference()["cases"]) {
    if (c["architecture"].as<std::string>() != "csc_mmss") continue;
    ADD_FAILURE() << "reference case " << c["id"].as<std::string>() << " for csc_mmss: add its parameters to this test";
  }
}

TEST(CscMmss, ReducesToTheorem61WithoutMasterFeedbackForOneMaster) {
  // k = 1, T = 0: Ch 6's conditions with r_m = −k_e (the Ch 10 master subtracts g r s_s) and
  // p = b_m k_e give k_m = 0 and the same k_s, r_s, G2 = g_s.
  design::CscMmssParams P;
  P.masters = {{0, -7.1429, 0.2656}};
  P.slave = {0, -6.25, 0.2729};
  P.lambda_m = Eigen::VectorXd::Ones(1);
  P.alpha = Eigen::VectorXd::Ones(1);
  P.k_e = 10;
  P.g_m = Eigen::VectorXd::Ones(1);
  P.T_m = P.T_s = Eigen::VectorXd::Zero(1);
  P.q = 6;
  const auto g = design::design_csc_mmss(P).gains();
  design::CscBilateralParams B;
  B.master = P.masters[0];
  B.slave = P.slave;
  B.k_e = 10;
  B.k_f = -1;
  B.T = 0;
  B.p = 0.2656 * 10;
  B.q = 6;
  const auto b = design::design_csc_bilateral(B).gains;
  EXPECT_NEAR(b.k_m, 0.0, 1e-12);
  EXPECT_NEAR(g.k_s, b.k_s, 1e-9 * std::abs(b.k_s));
  EXPECT_NEAR(g.r_s(0), b.r_s, 1e-9 * std::abs(b.r_s));
  EXPECT_NEAR(g.g_s(0), b.G2, 1e-9 * std::abs(b.G2));

  // T > 0: Theorem 6.2 with p = minus our second Taylor pole has a root with k_m = 0 equal to ours.
  P.T_m = P.T_s = Eigen::VectorXd::Constant(1, 0.2);
  const auto D = design::design_csc_mmss(P);
  ASSERT_TRUE(std::isfinite(D.mean_pole));
  ASSERT_LT(D.mean_pole, 0);
  B.T = 0.2;
  B.p = -D.mean_pole;
  const auto d6 = design::design_csc_bilateral(B);
  bool found = false;
  for (const auto& r : d6.regular)
    if (std::abs(r.k_m) < 1e-7 && std::abs(r.k_s - D.gains().k_s) < 1e-7 * std::abs(r.k_s) &&
        std::abs(r.r_s - D.gains().r_s(0)) < 1e-7 * std::abs(r.r_s) && std::abs(r.G2 - D.gains().g_s(0)) < 1e-7 * std::abs(r.G2))
      found = true;
  EXPECT_TRUE(found);
}

TEST(CscMmss, ClosedLoopHasTheDesignedPolesPlusKMinusOneMarginalModes) {
  for (const auto& P : {ch10(), generic()}) {
    const int k = P.k();
    const design::CscMmssDesign D = design::design_csc_mmss(P);
    const Eigen::VectorXcd ev = taylor(test_loop(P, D.gains()).sys).eigenvalues();
    ASSERT_EQ(ev.size(), 2 * k + 2);
    EXPECT_EQ(count_near(ev, -P.q, 1e-7), 1) << "composite error pole";
    EXPECT_EQ(count_near(ev, 0.0, 1e-9), k - 1) << "marginal composite modes";
    // x_1 = (s − x_2)/λ: one pole −λ per plant.
    for (int j = 0; j < k; ++j) EXPECT_GE(count_near(ev, -P.lambda_m(j), 1e-7), 1);
    EXPECT_GE(count_near(ev, -P.lambda_s, 1e-7), 1);
    EXPECT_EQ(count_near(ev, D.mean_pole, 1e-7 * std::max(1.0, std::abs(D.mean_pole))), 1) << "composite-mean pole";
    EXPECT_LT(D.mean_pole, 0);
    // The composite spectrum of the design is the same.
    EXPECT_EQ(count_near(D.taylor_poles, -P.q, 1e-7), 1);
    EXPECT_EQ(count_near(D.taylor_poles, 0.0, 1e-9), k - 1);
    // The true delayed loop: s = 0 is a root of multiplicity k − 1 (rank of Δ(0) drops by k − 1).
    Eigen::MatrixXd A0 = test_loop(P, D.gains()).sys.A0;
    for (const auto& d : test_loop(P, D.gains()).sys.delayed) A0 += d.A;
    Eigen::FullPivLU<Eigen::MatrixXd> lu(A0);
    lu.setThreshold(1e-10);
    EXPECT_EQ(lu.rank(), 2 * k + 2 - (k - 1));
  }
  // Delay-free, identical masters: the mean pole is −Σ α_j b_m^j g_mj r_mj (= −2.656 for Ch 10).
  auto P = ch10();
  P.T_m.setZero();
  P.T_s.setZero();
  EXPECT_NEAR(design::design_csc_mmss(P).mean_pole, -0.2656 * 10 * P.alpha.sum(), 1e-9);
}

TEST(CscMmss, ArchitectureLoopIsTheTestLoopAndTheReportSaysMarginal) {
  auto trial = runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), {});
  const auto* arch = dynamic_cast<const control::CscMmssArchitecture*>(trial->arch.get());
  ASSERT_NE(arch, nullptr);
  const auto& P = arch->params();
  // The loop the report analyses (probed from the runtime law objects) is the one written here.
  std::vector<control::MmssMasterLaw> ms;
  for (int j = 0; j < P.k(); ++j) ms.push_back(control::make_mmss_master_law(P, arch->gains(), j));
  const auto probed = control::build_mmss_loop(ms, control::make_mmss_slave_law(P, arch->gains()), P, P.T_m, P.T_s);
  const TestLoop mine = test_loop(P, arch->gains());
  EXPECT_LT((taylor(probed.system) - taylor(mine.sys)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((probed.B - mine.B).cwiseAbs().maxCoeff(), 1e-12);

  const auto& r = trial->report;
  EXPECT_EQ(r.taylor_verdict, "marginal");
  EXPECT_EQ(r.delayed_verdict, "marginal");
  EXPECT_FALSE(r.truly_unstable);  // the nodes run it ...
  bool warned = false;
  for (const auto& w : r.warnings) warned = warned || w.find("marginal") != std::string::npos;
  EXPECT_TRUE(warned);  // ... with a warning
  // No strict Lyapunov function exists with marginal modes: the report says why, not a P.
  EXPECT_NE(r.theorem.find("No Lyapunov certificate (Lyapunov LMI on Ã of Eq 10.6)"), std::string::npos) << r.theorem;
  int zeros = 0;
  double rest = -INFINITY;
  for (const auto& s : r.delayed_roots) {
    if (std::abs(s) < 1e-6) ++zeros;
    else rest = std::max(rest, s.real());
  }
  EXPECT_EQ(zeros, 2);
  EXPECT_LT(rest, -0.5);
  // Steady state under equal forces: F_r = F_e = F_m, x_s1 = F_m/(g_m k_e λ_s).
  auto ss = [&](const std::string& n) {
    for (const auto& q : r.steady_state)
      if (q.name == n) return q.value;
    ADD_FAILURE() << "no " << n;
    return std::nan("");
  };
  EXPECT_NEAR(ss("x_s1_per_N (equal forces)"), 0.1, 1e-9);
  EXPECT_NEAR(ss("F_r2_per_N"), 1.0, 1e-9);
  EXPECT_NEAR(ss("F_e_per_N"), 1.0, 1e-9);
  EXPECT_LT(std::abs(ss("sum_alpha_s_m_minus_s_s")), 1e-9);
  // A rest state exists only for equal forces.
  EXPECT_TRUE(design::csc_mmss_rest(P, arch->gains(), Eigen::Vector3d(0.25, 0.25, 0.25)).has_value());
  EXPECT_FALSE(design::csc_mmss_rest(P, arch->gains(), Eigen::Vector3d(0.25, 0.25, 0.35)).has_value());
}

TEST(CscMmss, APerturbedGainOrDelayFailsTheConditions) {
  const auto P = ch10();
  const auto g = design::design_csc_mmss(P).gains();
  auto bad = g;
  bad.k_s *= 1.01;
  EXPECT_GT(design::csc_mmss_residuals(P, bad).cwiseAbs().maxCoeff(), 1e-3);
  bad = g;
  bad.g_s(1) *= 1.01;
  EXPECT_GT(design::csc_mmss_residuals(P, bad).cwiseAbs().maxCoeff(), 1e-3);
  bad = g;
  bad.r_s(2) *= 1.01;
  EXPECT_GT(design::csc_mmss_residuals(P, bad).cwiseAbs().maxCoeff(), 1e-3);
  // The same gains for another delay: the error is no longer autonomous in the test's loop.
  auto P2 = P;
  P2.T_s(2) = 0.25;
  const TestLoop L = test_loop(P2, g);
  const Eigen::RowVectorXd l = error_functional(P2);
  EXPECT_GT((l * taylor(L.sys) + P.q * l).cwiseAbs().maxCoeff(), 1e-2);
  // And the trial file's explicit gains path: the designed gains reproduce zero residuals.
  std::vector<std::string> o = {"design.gains.k_s=" + std::to_string(g.k_s * 1.05)};
  auto vec = [](const Eigen::VectorXd& v) {
    std::string s = "[";
    for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v(i));
    return s + "]";
  };
  o.push_back("design.gains.r_s=" + vec(g.r_s));
  o.push_back("design.gains.g_s=" + vec(g.g_s));
  auto trial = runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), o);
  bool residual_warned = false;
  for (const auto& w : trial->report.warnings) residual_warned = residual_warned || w.find("given gains") != std::string::npos;
  EXPECT_TRUE(residual_warned);
  const auto* arch = dynamic_cast<const control::CscMmssArchitecture*>(trial->arch.get());
  ASSERT_NE(arch, nullptr);
  EXPECT_NEAR(arch->gains().k_s, g.k_s * 1.05, 1e-4 * std::abs(g.k_s));
  // The report's gain names one by one (what csc-tune sets) are accepted too.
  std::vector<std::string> o2 = {"design.gains.k_s=" + std::to_string(g.k_s)};
  for (int j = 0; j < 3; ++j) {
    o2.push_back("design.gains.r_s" + std::to_string(j + 1) + "=" + std::to_string(g.r_s(j) * 1.1));
    o2.push_back("design.gains.g_s" + std::to_string(j + 1) + "=" + std::to_string(g.g_s(j)));
  }
  auto t2 = runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), o2);
  const auto* a2 = dynamic_cast<const control::CscMmssArchitecture*>(t2->arch.get());
  ASSERT_NE(a2, nullptr);
  EXPECT_NEAR(a2->gains().r_s(2), g.r_s(2) * 1.1, 1e-4 * std::abs(g.r_s(2)));
  for (const auto& q : t2->report.gains)
    if (q.name == "r_s3") EXPECT_NEAR(q.value, g.r_s(2) * 1.1, 1e-4 * std::abs(g.r_s(2)));
  o2.push_back("design.gains.r_s=[1,2,3]");
  EXPECT_THROW(runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), o2), config::ConfigError);
}

TEST(CscMmss, BadInputIsAConfigError) {
  EXPECT_THROW(runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), {"design.alpha=[0.5,0.5]"}), config::ConfigError);
  EXPECT_THROW(runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), {"design.q=0"}), config::ConfigError);
  EXPECT_THROW(runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), {"design.T_m=[0.1,0.2]"}), config::ConfigError);
}

TEST(CscMmss, NodeLawsStepWithoutAllocating) {
  auto trial = runtime::load_trial(test::source_path("config/ch10_3x1.yaml"), {});
  device::DeviceState st{};
  st.position[0] = 0.01;
  st.velocity[0] = 0.002;
  std::array<transport::Sample, 8> in{};
  for (auto& x : in) {
    x.n = 1;
    x.v[0] = 0.02;
  }
  control::LawStep io;
  io.device = &st;
  for (std::size_t i = 0; i < in.size(); ++i) io.in[i].sample = &in[i];
  int stepped = 0;
  const long before = g_allocations.load();
  for (auto& n : trial->nodes) {
    if (n.role == "operator") continue;
    for (int r = 0; r < 1000; ++r) n.law->step(io);
    EXPECT_TRUE(std::isfinite(io.command[0])) << n.name;
    ++stepped;
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(stepped, 4);
  {  // positive control: the counter sees an allocation
    const long a = g_allocations.load();
    std::vector<double> v(100, 1.0);
    asm volatile("" : : "r"(v.data()) : "memory");
    EXPECT_GE(g_allocations.load() - a, 1);
  }
  static_assert(noexcept(std::declval<control::MmssSlaveNodeLaw&>().step(io)));
  static_assert(noexcept(std::declval<control::MmssMasterNodeLaw&>().step(io)));
}

TEST(CscMmss, PrintedEq1012CannotHoldTheDerivedOneDoes) {
  // Eq (10.10)–(10.12) written per master from Eq (10.8) with ρ = Σ(β_j + α_j) d_j / D:
  // the derived per-j form of Eq (10.12) holds at the solved gains; the printed one (a Σ_j in
  // front of (b_s g_sj − β_j b_m^j)) would need the same left side for every j and fails.
  const auto P = ch10();
  const auto g = design::design_csc_mmss(P).gains();
  const int k = P.k();
  const double bs = P.slave.b;
  Eigen::VectorXd beta(k), d(k), bc(k);
  for (int j = 0; j < k; ++j) {
    const double bm = P.masters[static_cast<std::size_t>(j)].b;
    beta(j) = bs * g.r_s(j) * P.T_s(j);
    bc(j) = bm * g.g_m(j) * g.r_m(j);
    d(j) = bc(j) * P.T_m(j);
  }
  const double D = 1 + beta.dot(d);
  const double rho = (beta + P.alpha).dot(d) / D;
  double derived = 0, printed = 0, sumX = 0;
  for (int j = 0; j < k; ++j) sumX += bs * g.g_s(j) - beta(j) * P.masters[static_cast<std::size_t>(j)].b;
  for (int j = 0; j < k; ++j) {
    const double bm = P.masters[static_cast<std::size_t>(j)].b;
    const double X = bs * g.g_s(j) - beta(j) * bm, rhs = bs * g.g_s(j) - (beta(j) + P.alpha(j)) * bm;
    derived = std::max(derived, std::abs(rhs - rho * X));
    printed = std::max(printed, std::abs(rhs - rho * sumX));
    // Eq (10.11) as printed (it is right): b_s r_sj (1 − ρ) = α_j q.
    EXPECT_NEAR(bs * g.r_s(j) * (1 - rho), P.alpha(j) * P.q, 1e-9);
  }
  // Eq (10.10) with the Σ_j restored.
  EXPECT_NEAR(g.k_s + (beta + P.alpha).dot(bc) - rho * (g.k_s + beta.dot(bc)), -P.q, 1e-9);
  EXPECT_LT(derived, 1e-10);
  EXPECT_GT(printed, 1e-2);
}

// design_and_simulate — csc-teleop used as a library by an application of its own.
//
// 1. Designs the bilateral composite state convergence gains of Theorem 6.2 (Eq 6.28-6.31)
//    for the virtual plants of Eq (6.44) with a one-way delay T = 0.5 s, p = 1.7, q = 4,
//    k_e = 50 N·m/rad: the thesis prints the result as Eq (6.47).
// 2. Loads a trial file (the library designs its gains from the YAML) and runs it on the
//    offline simulator, then prints the final master and slave positions next to the steady
//    state the design predicts.
//
// usage: design_and_simulate TRIAL.yaml OUTPUT_DIR
#include <cstdio>
#include <exception>
#include <string>

#include "design/csc_bilateral.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s TRIAL.yaml OUTPUT_DIR\n", argv[0]);
    return 2;
  }
  try {
    csc::design::CscBilateralParams p;
    p.master = {0.0, -7.1429, 0.2656};  // x2' = a1 x1 + a2 x2 + b u, Eq (6.44)
    p.slave = {0.0, -6.25, 0.2729};
    p.k_e = 50.0;
    p.T = 0.5;
    p.p = 1.7;
    p.q = 4.0;
    const csc::design::CscBilateralDesign d = csc::design::design_csc_bilateral(p);
    std::printf("designed: G2=%.6g k_m=%.6g k_s=%.6g r_s=%.6g r_m=%.6g (%zu regular solution(s))\n", d.gains.G2,
                d.gains.k_m, d.gains.k_s, d.gains.r_s, d.gains.r_m, d.regular.size());

    auto trial = csc::runtime::load_trial(argv[1], {});
    std::printf("trial %s: %s\n", trial->id.c_str(), trial->report.architecture.c_str());
    for (const auto& g : trial->report.gains) std::printf("  gain %s=%.6g\n", g.name.c_str(), g.value);
    const auto r = csc::runtime::simulate(*trial, {argv[2], -1, 0});
    const std::string out = argv[2];
    const auto master = csc::runtime::read_recording(out + "/master.csv");
    const auto slave = csc::runtime::read_recording(out + "/slave.csv");
    std::printf("simulated %.3f s in %llu periods, %zu fault(s)\n", r.simulated_s,
                static_cast<unsigned long long>(r.ticks), r.faults.size());
    std::printf("final: x_m1=%.6g x_s1=%.6g\n", master.final_mean("x_m1", 0.1), slave.final_mean("x_s1", 0.1));
    for (const auto& q : trial->report.steady_state) std::printf("  predicted %s=%.6g %s\n", q.name.c_str(), q.value, q.unit.c_str());
    return r.faults.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "design_and_simulate: %s\n", e.what());
    return 2;
  }
}

#include "model/two_link_arm_keys.hpp"

#include <limits>

#include "config/section.hpp"

namespace csc::model {

TwoLinkArmParams read_two_link_arm(const config::Section& a) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  TwoLinkArmParams p;
  p.m1_kg = a.number("m1_kg", {"kg", 0, inf, true, "mass of link 1 (point mass at its end, Eq 8.2)"});
  p.m2_kg = a.number("m2_kg", {"kg", 0, inf, true, "mass of link 2 (point mass at its end, Eq 8.2)"});
  p.l1_m = a.number("l1_m", {"m", 0, inf, true, "length of link 1 (the thesis' l, Eq 8.2)"});
  p.l2_m = a.number_or("l2_m", p.l1_m, {"m", 0, inf, true, "length of link 2 (default l1_m, as in the thesis)"});
  p.g_m_s2 = a.number_or("g_m_s2", 9.81, {"m/s²", 0, 100, false, "gravity (Eq 8.4); q = 0 hangs straight down"});
  return p;
}

}  // namespace csc::model

// csc-teleop — the trial-file keys of a two-link arm (Eq 8.1–8.4): one definition, read by
// the two_link_arm_sim device for the simulated (actual) arm and by the csc_mdof architecture
// for the nominal arms its laws cancel (a YAML anchor can give both the same values).
#pragma once

#include "model/two_link_arm.hpp"

namespace csc::config {
class Section;
}

namespace csc::model {

/// Reads `{m1_kg, m2_kg, l1_m, l2_m (default l1_m), g_m_s2 (default 9.81)}` (Eq 8.2/8.4).
TwoLinkArmParams read_two_link_arm(const config::Section& arm);

}  // namespace csc::model

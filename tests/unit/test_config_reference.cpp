// docs/config-reference.md is generated from the loader's schema, not written by hand: this test
// regenerates it from every shipped scenario and fails when the committed file differs (a key
// added, renamed or re-documented without regenerating), and checks that the reference really
// lists what the loader reads (a vacuous or truncated table would not carry these keys).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "runtime/config_reference.hpp"
#include "support/reference.hpp"

using namespace csc;

namespace {
std::vector<std::string> shipped_scenarios() {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(test::source_path("config")))
    if (e.path().extension() == ".yaml") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}
}  // namespace

TEST(ConfigReference, CommittedFileIsTheGeneratedOne) {
  const std::string generated = runtime::config_reference(shipped_scenarios());
  std::ifstream in(test::source_path("docs/config-reference.md"));
  ASSERT_TRUE(in) << "docs/config-reference.md is missing: build/nodes/csc-config-reference > docs/config-reference.md";
  const std::string committed((std::istreambuf_iterator<char>(in)), {});
  EXPECT_TRUE(committed == generated)
      << "docs/config-reference.md is stale: regenerate it with build/nodes/csc-config-reference > docs/config-reference.md";
}

TEST(ConfigReference, ListsWhatTheLoaderReads) {
  const std::string ref = runtime::config_reference(shipped_scenarios());
  for (const char* key : {"`trial.rate_hz`", "`safety.peer_timeout_s`", "`safety.reengage_ramp_s`", "`runtime.processes`",
                          "`nodes.<node>.host`", "`nodes.<node>.process`", "`nodes.<node>.device.type`",
                          "`network.backend`", "`design.T_s`"})
    EXPECT_NE(ref.find(key), std::string::npos) << key << " is not in the reference";
  // Every architecture a scenario uses has its design section, with units where they apply.
  for (const char* arch : {"### `csc_bilateral`", "### `csc_multilateral`", "### `sc_extended_dob`", "### `csc_mdof`"})
    EXPECT_NE(ref.find(arch), std::string::npos) << arch;
  EXPECT_NE(ref.find("| `trial.rate_hz` | number | Hz |"), std::string::npos);
  // A file that does not load is an error, not a silently shorter reference.
  EXPECT_THROW(runtime::config_reference({test::source_path("config/does_not_exist.yaml")}), std::exception);
}

// csc-config-reference: prints the trial-file reference (Markdown) generated from the schema
// the loader records while reading trial files — by default every shipped scenario, which is
// how docs/config-reference.md is made: build/nodes/csc-config-reference > docs/config-reference.md
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "config/value.hpp"
#include "runtime/config_reference.hpp"
#include "runtime/node_process.hpp"
#include "version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"csc-config-reference: the trial-file reference generated from the loader's schema (Markdown)"};
  std::vector<std::string> files;
  app.add_option("trials", files, "trial files to read (default: every config/*.yaml of the source tree)");
  app.set_version_flag("--version", std::string("csc-teleop ") + csc::kVersion);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : csc::runtime::kExitConfig;
  }
  if (files.empty()) {
    for (const auto& e : std::filesystem::directory_iterator(std::string(CSC_SOURCE_DIR) + "/config"))
      if (e.path().extension() == ".yaml") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
  }
  try {
    std::fputs(csc::runtime::config_reference(files).c_str(), stdout);
  } catch (const csc::config::ConfigError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return csc::runtime::kExitConfig;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return csc::runtime::kExitInternal;
  }
  return 0;
}

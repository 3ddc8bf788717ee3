// Test support: a device made through the registry from a YAML text (`device: {...}`), and the
// ConfigError a loader throws.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <initializer_list>
#include <memory>
#include <string>

#include "config/section.hpp"
#include "config/value.hpp"
#include "device/registry.hpp"

namespace csc::test {

/// The ConfigError `f` throws (a test failure if it throws none).
inline config::ConfigError expect_config_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const config::ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return config::ConfigError(config::Mark{}, "", "");
}

/// Expects connecting `d` to fail with a DeviceOpenError whose message contains each of
/// `parts` (a test failure naming `what` when it connects, or a part is missing).
inline void expect_open_error(device::Device& d, const std::string& what, std::initializer_list<std::string> parts) {
  try {
    d.connect();
    ADD_FAILURE() << what << ": connect did not throw";
  } catch (const device::DeviceOpenError& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << what << ": " << e.what();
  }
}

/// A device with the parsed document it was made from (sections point into it).
struct MadeDevice {
  config::Value doc;
  std::unique_ptr<device::Device> dev;
};

/// Parses `yaml` (file name "dev.yaml"), creates its `device` section through the global
/// registry and, when `check_keys`, refuses unknown keys as the trial loader does.
inline MadeDevice make_device(const std::string& yaml, const device::DeviceContext& ctx = {}, bool check_keys = true) {
  MadeDevice m;
  m.doc = config::parse_text(yaml, "dev.yaml");
  config::Section root(m.doc, "", nullptr);
  m.dev = device::DeviceRegistry::global().create(root.section("device"), ctx);
  if (check_keys) config::check_unknown_keys(m.doc);
  return m;
}

}  // namespace csc::test

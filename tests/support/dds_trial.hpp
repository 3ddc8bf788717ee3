// Test support for trials over DDS: an isolated domain and partition per test, argument
// lists, and a guard that leaves no csc process or Fast DDS shared-memory file behind.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/process.hpp"

namespace csc::test {

/// A domain and partition no other test run uses at the same time.
struct Isolation {
  int domain;
  std::string partition;
  explicit Isolation(int salt) {
    domain = 20 + static_cast<int>((getpid() + salt) % 60);
    partition = "it-" + std::to_string(getpid()) + "-" + std::to_string(salt);
  }
  std::vector<std::string> sets() const {
    return {"--set", "network.domain=" + std::to_string(domain), "--set", "network.partition=" + partition};
  }
};

/// a followed by b (argument lists).
inline std::vector<std::string> cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

/// Whatever happens, no csc process or Fast DDS shared-memory file this test started survives.
class Leftovers {
 public:
  Leftovers() : shm_(fastdds_shm_files()) {}
  ~Leftovers() {
    kill_our_csc_processes();
    for (const auto& f : fastdds_shm_files())
      if (!shm_.count(f)) std::filesystem::remove("/dev/shm/" + f);
  }
  void expect_none(int wait_ms = 3000) const {
    std::vector<pid_t> left;
    for (int i = 0; i < wait_ms / 100; ++i) {
      left = our_csc_processes();
      if (left.empty()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    EXPECT_TRUE(left.empty()) << left.size() << " csc processes left behind";
    std::vector<std::string> files;
    for (const auto& f : fastdds_shm_files())
      if (!shm_.count(f)) files.push_back(f);
    EXPECT_TRUE(files.empty()) << files.size() << " new Fast DDS files in /dev/shm, first: " << (files.empty() ? "" : files[0]);
  }

 private:
  std::set<std::string> shm_;
};

}  // namespace csc::test

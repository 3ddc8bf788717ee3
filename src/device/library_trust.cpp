#include "device/library_trust.hpp"

#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace csc::device {

namespace {

namespace fs = std::filesystem;

fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

// `p` with every symbolic link and '..' resolved (as far as it exists).
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? fs::absolute(p).lexically_normal() : r;
}

bool inside(const fs::path& file, const fs::path& dir) {
  auto f = file.begin();
  for (const auto& part : dir) {
    if (part.empty()) continue;  // a trailing '/'
    if (f == file.end() || *f != part) return false;
    ++f;
  }
  return f != file.end();
}

}  // namespace

std::vector<std::string> device_plugin_search_path() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("CSC_DEVICE_PLUGIN_PATH")) {
    std::stringstream ss(env);
    std::string d;
    while (std::getline(ss, d, ':'))
      if (!d.empty()) dirs.push_back(d);
  }
  const fs::path exe = executable_dir();
  if (!exe.empty()) dirs.push_back((exe.parent_path() / CSC_DEVICE_PLUGIN_RELDIR).lexically_normal().string());
  return dirs;
}

std::string untrusted_library_reason(const std::string& file) {
  const fs::path f = resolved(file);
  std::string dirs;
  for (const auto& d : device_plugin_search_path()) {
    if (inside(f, resolved(d))) return "";
    dirs += (dirs.empty() ? "" : ", ") + d;
  }
  return "'" + f.string() + "' is outside the driver directories (" + (dirs.empty() ? "none" : dirs) +
         "): a trial file may load a library by path only from them, as loading it runs its code; to trust "
         "this file's directory, add it to $CSC_DEVICE_PLUGIN_PATH";
}

}  // namespace csc::device

// csc-teleop — a vendor's shared library loaded at run time by an in-tree driver plugin
// (OpenHaptics' libHD.so, Quanser's libhil.so), the way CHAI3D loads the Phantom's: the
// driver builds and installs on every machine, and the library is needed only where the device
// is opened. The calls are declared by the driver itself from the vendor's documented
// prototypes; no vendor header is needed to build.
#pragma once

#include <dlfcn.h>

#include <cstdint>
#include <ctime>
#include <stdexcept>
#include <string>

#include "csc_teleop/device_plugin.hpp"
#include "device/library_trust.hpp"

namespace csc::device::vendor {

/// The vendor library of key `key`: a name for the dynamic linker's search (`fallback` by
/// default), or a path, which must lie in a driver directory (device/library_trust.hpp: a
/// trial file chooses no code outside them); refused through `cfg` otherwise.
inline std::string library_key(const csc::plugin::Config& cfg, const std::string& key, const std::string& fallback,
                               const std::string& what) {
  const std::string doc = what + ": a name for the dynamic linker (LD_LIBRARY_PATH) or a path inside a driver directory "
                                 "($CSC_DEVICE_PLUGIN_PATH)";
  const std::string file = cfg.text_or(key, fallback, {doc.c_str()});
  if (file.find('/') != std::string::npos)
    if (const std::string why = untrusted_library_reason(file); !why.empty()) cfg.fail(key, what + " " + why);
  return file;
}

/// CLOCK_MONOTONIC now, ns: the clock of the node's loop, for the times a driver stamps in its
/// vendor's threads (servo ticks, the watchdog's last write).
inline std::int64_t monotonic_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// A dlopen'ed vendor library. Never dlclosed: the vendor may keep threads running code from
/// it until the process ends (OpenHaptics' scheduler, a HIL task's driver).
class Library {
 public:
  /// Loads `file` (a name for the dynamic linker's search, or a path). `what` names the library
  /// in errors ("the OpenHaptics HD library"), `hint` says how to get it. Throws
  /// std::runtime_error with dlopen's reason.
  Library(const std::string& file, const std::string& what, const std::string& hint) : file_(file), what_(what) {
    dlerror();
    handle_ = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle_ == nullptr) {
      const char* why = dlerror();
      throw std::runtime_error("cannot load " + what + " '" + file + "': " + (why ? why : "dlopen failed") + " (" + hint +
                               ")");
    }
  }
  Library(const Library&) = delete;
  Library& operator=(const Library&) = delete;

  /// The function `name` of the library (or of a library it depends on, as dlsym searches
  /// them), as a pointer of type F. Throws when the library has none: not the vendor's library.
  template <class F>
  F function(const char* name) const {
    dlerror();
    void* p = dlsym(handle_, name);
    if (p == nullptr)
      throw std::runtime_error("'" + file_ + "' has no function " + name + ": it is not " + what_ +
                               " this driver was written for");
    return reinterpret_cast<F>(p);
  }

  /// Like function(), but null when absent (an optional call).
  template <class F>
  F optional_function(const char* name) const noexcept {
    dlerror();
    return reinterpret_cast<F>(dlsym(handle_, name));
  }

  /// The file given to dlopen.
  const std::string& file() const noexcept { return file_; }

 private:
  std::string file_, what_;
  void* handle_ = nullptr;
};

}  // namespace csc::device::vendor

// csc-teleop — C++ helpers for writing a device driver plugin (csc_teleop/device_plugin.h).
//
// Header-only and standalone (the C ABI header and the standard library): a driver built
// outside csc-teleop includes it and needs no csc-teleop library.
//
//   class MyArm final : public csc::plugin::Driver { ... };
//   csc::plugin::Driver* create_my_arm(const csc::plugin::Config& cfg, csc_device_info& info) {
//     const double gain = cfg.number_or("gain", 1.0, {"", 0, 10, true, "amplifier gain"});
//     ...fill info...
//     return new MyArm(gain);
//   }
//   CSC_DEVICE_PLUGIN("my_arm", "my arm on its vendor bus", create_my_arm)
//
// Config reads throw csc::plugin::ConfigFailed when the host refused a value (it holds the
// error with file, line and key); any exception out of the create function or out of
// Driver::open/start is turned into the ABI's error return, so no C++ exception crosses the
// C boundary.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "csc_teleop/device_plugin.h"

namespace csc::plugin {

/// Constraints and documentation of a numeric key (the layout of config::NumberSpec).
struct NumberSpec {
  const char* unit = "";                                   ///< e.g. "N/m"; "" dimensionless
  double min = -std::numeric_limits<double>::infinity();   ///< lowest accepted value
  double max = std::numeric_limits<double>::infinity();    ///< highest accepted value
  bool min_exclusive = false;                              ///< the value must be > min
  const char* doc = "";                                    ///< one line for the config reference
};
/// Documentation of a non-numeric key.
struct KeySpec {
  const char* doc = "";  ///< one line for the config reference
};
/// Documentation of a list of rows, e.g. `[[t_s, x_m], ...]`.
struct RowsSpec {
  const char* row_form = "";    ///< how one row is written, e.g. "[t_s, x_m]"
  const char* unit = "";        ///< units of the columns, e.g. "s, m"
  const char* constraint = "";  ///< rules the driver checks itself (fail_row), for the reference
  const char* doc = "";         ///< one line for the config reference
};

/// The host refused a value; it holds the error (file, line, key).
class ConfigFailed : public std::exception {
 public:
  /// A fixed text: the message that matters is the host's.
  const char* what() const noexcept override { return "configuration refused by the host"; }
};

/// A map of the trial file, read through the host (the C++ face of csc_host_api).
class Config {
 public:
  using number_spec = NumberSpec;
  using key_spec = KeySpec;
  using rows_spec = RowsSpec;

  /// The map `cfg` of the trial file, read through `host` (both as `create` receives them).
  Config(const csc_host_api* host, const csc_config* cfg) noexcept : host_(host), cfg_(cfg) {}

  /// The host (role, loop period, log).
  const csc_host_api& host() const noexcept { return *host_; }
  /// `key` is present and not null.
  bool has(const std::string& key) const { return host_->has(cfg_, key.c_str()) == 1; }

  /// A required finite number within `s`.
  double number(const std::string& key, const NumberSpec& s) const { return read_number(key, nullptr, s); }
  /// A finite number within `s`, `fallback` when absent.
  double number_or(const std::string& key, double fallback, const NumberSpec& s) const {
    return read_number(key, &fallback, s);
  }
  /// A required whole number within `s`.
  long integer(const std::string& key, const NumberSpec& s) const { return read_integer(key, nullptr, s); }
  /// A whole number within `s`, `fallback` when absent.
  long integer_or(const std::string& key, long fallback, const NumberSpec& s) const {
    const std::int64_t f = fallback;
    return read_integer(key, &f, s);
  }
  /// A required true/false.
  bool boolean(const std::string& key, const KeySpec& s) const { return read_boolean(key, nullptr, s); }
  /// true/false, `fallback` when absent.
  bool boolean_or(const std::string& key, bool fallback, const KeySpec& s) const {
    const std::int32_t f = fallback ? 1 : 0;
    return read_boolean(key, &f, s);
  }
  /// A required string (at most 4095 bytes).
  std::string text(const std::string& key, const KeySpec& s) const { return read_text(key, nullptr, s); }
  /// A string, `fallback` when absent.
  std::string text_or(const std::string& key, const std::string& fallback, const KeySpec& s) const {
    return read_text(key, fallback.c_str(), s);
  }
  /// A required string, one of `choices`.
  std::string choice(const std::string& key, const std::vector<std::string>& choices, const KeySpec& s) const {
    return read_choice(key, nullptr, choices, s);
  }
  /// One of `choices`, `fallback` (one of them) when absent.
  std::string choice_or(const std::string& key, const std::string& fallback, const std::vector<std::string>& choices,
                        const KeySpec& s) const {
    return read_choice(key, fallback.c_str(), choices, s);
  }
  /// A required list of `min_count` to `max_count` finite numbers, each within `s`.
  std::vector<double> numbers(const std::string& key, const NumberSpec& s, std::size_t min_count = 1,
                              std::size_t max_count = 64) const {
    std::vector<double> out(max_count);
    std::size_t n = 0;
    const csc_number_spec cs = c_spec(s);
    check(host_->numbers(cfg_, key.c_str(), &cs, min_count, max_count, out.data(), &n));
    out.resize(n);
    return out;
  }
  /// Rows of `columns` finite numbers (at most 4096 rows); absent and not `required`: none.
  /// Rules between rows are the driver's: report them with fail_row.
  std::vector<std::vector<double>> rows(const std::string& key, std::size_t columns, const RowsSpec& s,
                                        bool required) const {
    constexpr std::size_t kMaxRows = 4096;
    std::vector<double> flat(kMaxRows * columns);
    std::size_t n = 0;
    check(host_->rows(cfg_, key.c_str(), columns, s.row_form, s.unit, s.constraint, s.doc, required ? 1 : 0,
                      flat.data(), kMaxRows, &n));
    std::vector<std::vector<double>> out(n);
    for (std::size_t i = 0; i < n; ++i)
      out[i].assign(flat.begin() + static_cast<std::ptrdiff_t>(i * columns),
                    flat.begin() + static_cast<std::ptrdiff_t>((i + 1) * columns));
    return out;
  }
  /// A required nested map.
  Config section(const std::string& key, const KeySpec& s = {}) const {
    const csc_config* sub = nullptr;
    check(host_->section(cfg_, key.c_str(), 1, s.doc, &sub));
    return Config(host_, sub);
  }
  /// A nested map, nullopt when absent.
  std::optional<Config> optional_section(const std::string& key, const KeySpec& s = {}) const {
    const csc_config* sub = nullptr;
    check(host_->section(cfg_, key.c_str(), 0, s.doc, &sub));
    if (sub == nullptr) return std::nullopt;
    return Config(host_, sub);
  }
  /// Records the driver's own check that failed at `key` and throws.
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    host_->fail(cfg_, key.c_str(), problem.c_str());
    throw ConfigFailed();
  }
  /// Records the driver's own check that failed at row `row` of the list `key` and throws.
  [[noreturn]] void fail_row(const std::string& key, std::size_t row, const std::string& problem) const {
    host_->fail_row(cfg_, key.c_str(), row, problem.c_str());
    throw ConfigFailed();
  }

 private:
  static csc_number_spec c_spec(const NumberSpec& s) noexcept {
    return csc_number_spec{s.unit, s.min, s.max, s.min_exclusive ? 1 : 0, s.doc};
  }
  static void check(int rc) {
    if (rc != 0) throw ConfigFailed();
  }
  double read_number(const std::string& key, const double* fallback, const NumberSpec& s) const {
    double v = 0;
    const csc_number_spec cs = c_spec(s);
    check(host_->number(cfg_, key.c_str(), fallback, &cs, &v));
    return v;
  }
  long read_integer(const std::string& key, const std::int64_t* fallback, const NumberSpec& s) const {
    std::int64_t v = 0;
    const csc_number_spec cs = c_spec(s);
    check(host_->integer(cfg_, key.c_str(), fallback, &cs, &v));
    return static_cast<long>(v);
  }
  bool read_boolean(const std::string& key, const std::int32_t* fallback, const KeySpec& s) const {
    std::int32_t v = 0;
    check(host_->boolean(cfg_, key.c_str(), fallback, s.doc, &v));
    return v != 0;
  }
  std::string read_text(const std::string& key, const char* fallback, const KeySpec& s) const {
    char buf[4096];
    check(host_->text(cfg_, key.c_str(), fallback, s.doc, buf, sizeof buf));
    return buf;
  }
  std::string read_choice(const std::string& key, const char* fallback, const std::vector<std::string>& choices,
                          const KeySpec& s) const {
    std::vector<const char*> c;
    for (const auto& x : choices) c.push_back(x.c_str());
    std::size_t i = 0;
    check(host_->choice(cfg_, key.c_str(), fallback, c.data(), c.size(), s.doc, &i));
    return choices.at(i);
  }

  const csc_host_api* host_;
  const csc_config* cfg_;
};

/// A driver's object behind the C table. open/start may throw (the message becomes the ABI's
/// error text); the real-time calls may not.
class Driver {
 public:
  virtual ~Driver() = default;
  /// Connects to the hardware (before the node reports Ready). Default: nothing to open.
  virtual void open() {}
  /// Prepares a run from clock time t0_ns.
  virtual void start(std::int64_t t0_ns) = 0;
  /// Real-time; false: the device is faulted.
  virtual bool read(std::int64_t now_ns, csc_device_state& out) noexcept = 0;
  /// Real-time; command[0..n).
  virtual void write(std::int64_t now_ns, const double* command, int n) noexcept = 0;
  /// Real-time; idempotent.
  virtual void zero_output() noexcept = 0;
  /// The command watchdog (0: off); false: the device has none.
  virtual bool set_command_timeout(std::int64_t /*timeout_ns*/) { return false; }
  /// Output zero, hardware released.
  virtual void close() noexcept {}
  /// Real-time: the next tick of the device's servo loop, or CSC_SERVO_TIMEOUT at clock time
  /// `timeout_at_ns` (an enum csc_servo_wait). Only called when the driver set
  /// csc_device_info::servo_period_ns; default: no servo clock.
  virtual int wait_servo_tick(std::int64_t /*timeout_at_ns*/, csc_servo_tick& /*tick*/) noexcept {
    return CSC_SERVO_FAULT;
  }
};

/// The function that parses the keys, fills `info` and returns a new driver.
using CreateFn = Driver* (*)(const Config& cfg, csc_device_info& info);

namespace detail {
inline void copy_error(const char* what, char* error, std::size_t capacity) noexcept {
  if (error != nullptr && capacity > 0) std::snprintf(error, capacity, "%s", what);
}
inline Driver* self(csc_device* d) noexcept { return reinterpret_cast<Driver*>(d); }
}  // namespace detail

/// The C table of a driver made by `Create` (one per plugin library).
template <CreateFn Create>
const csc_device_plugin* table(const char* type, const char* summary) noexcept {
  static csc_device_plugin t = [&] {
    csc_device_plugin p{};
    p.abi_version = CSC_DEVICE_ABI_VERSION;
    p.struct_size = sizeof(csc_device_plugin);
    p.type = type;
    p.summary = summary;
    p.create = [](const csc_host_api* host, const csc_config* cfg, csc_device_info* info, char* error,
                  std::size_t capacity) -> csc_device* {
      try {
        return reinterpret_cast<csc_device*>(Create(Config(host, cfg), *info));
      } catch (const ConfigFailed&) {
        return nullptr;  // the host holds the error
      } catch (const std::exception& e) {
        detail::copy_error(e.what(), error, capacity);
        return nullptr;
      }
    };
    p.open = [](csc_device* d, char* error, std::size_t capacity) -> int {
      try {
        detail::self(d)->open();
        return 0;
      } catch (const std::exception& e) {
        detail::copy_error(e.what(), error, capacity);
        return -1;
      }
    };
    p.start = [](csc_device* d, std::int64_t t0_ns, char* error, std::size_t capacity) -> int {
      try {
        detail::self(d)->start(t0_ns);
        return 0;
      } catch (const std::exception& e) {
        detail::copy_error(e.what(), error, capacity);
        return -1;
      }
    };
    p.read = [](csc_device* d, std::int64_t now_ns, csc_device_state* out) -> int {
      return detail::self(d)->read(now_ns, *out) ? 0 : -1;
    };
    p.write = [](csc_device* d, std::int64_t now_ns, const double* command, std::int32_t n) {
      detail::self(d)->write(now_ns, command, n);
    };
    p.zero_output = [](csc_device* d) { detail::self(d)->zero_output(); };
    p.set_command_timeout = [](csc_device* d, std::int64_t ns) -> int {
      try {
        return detail::self(d)->set_command_timeout(ns) ? 0 : -1;
      } catch (...) {
        return -1;
      }
    };
    p.close = [](csc_device* d) { detail::self(d)->close(); };
    p.destroy = [](csc_device* d) { delete detail::self(d); };
    p.wait_servo_tick = [](csc_device* d, std::int64_t timeout_at_ns, csc_servo_tick* tick) -> int {
      return detail::self(d)->wait_servo_tick(timeout_at_ns, *tick);
    };
    return p;
  }();
  return &t;
}

}  // namespace csc::plugin

/// Exports the two symbols of a plugin whose driver `CREATE` makes (a csc::plugin::CreateFn).
#define CSC_DEVICE_PLUGIN(TYPE, SUMMARY, CREATE)                                                   \
  extern "C" CSC_DEVICE_PLUGIN_EXPORT std::uint32_t csc_device_plugin_abi_version(void) {          \
    return CSC_DEVICE_ABI_VERSION;                                                                  \
  }                                                                                                 \
  extern "C" CSC_DEVICE_PLUGIN_EXPORT const csc_device_plugin* csc_device_plugin_get(void) {       \
    return ::csc::plugin::table<CREATE>(TYPE, SUMMARY);                                             \
  }

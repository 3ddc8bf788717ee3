#include "device/plugin_device.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>

#include "device/library_trust.hpp"

namespace csc::device {

namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------
// The host API: a driver's typed reads, served by config::Section (so its keys get the
// same errors, unknown-key check and config reference entries as a builtin device's).

struct CreateScope;

// What a csc_config* points to.
struct HostConfig {
  config::Section section;
  CreateScope* scope;
};

struct CreateScope {
  std::exception_ptr error;          // the first refused read; rethrown after create
  std::deque<HostConfig> children;   // nested maps handed out (stable addresses)
};

const HostConfig* host_of(const csc_config* c) noexcept { return reinterpret_cast<const HostConfig*>(c); }
const csc_config* handle_of(const HostConfig* h) noexcept { return reinterpret_cast<const csc_config*>(h); }

config::NumberSpec spec_of(const csc_number_spec* s) {
  if (s == nullptr) return {};
  return config::NumberSpec{s->unit ? s->unit : "", s->min, s->max, s->min_exclusive != 0, s->doc ? s->doc : ""};
}

const char* str_or_empty(const char* s) noexcept { return s ? s : ""; }

// Runs `f(section)`; an exception becomes -1 with the error kept for the host. After the first
// error every further read fails too: the first one is what the user sees.
template <class F>
int guarded(const csc_config* c, const char* key, F&& f) noexcept {
  const HostConfig* h = host_of(c);
  if (h == nullptr || h->scope == nullptr || key == nullptr) return -1;
  if (h->scope->error) return -1;
  try {
    f(h->section, std::string(key));
    return 0;
  } catch (...) {
    h->scope->error = std::current_exception();
    return -1;
  }
}

int api_has(const csc_config* c, const char* key) {
  const HostConfig* h = host_of(c);
  if (h == nullptr || key == nullptr) return 0;
  return h->section.has(key) ? 1 : 0;
}

int api_number(const csc_config* c, const char* key, const double* fallback, const csc_number_spec* spec, double* out) {
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    *out = fallback ? s.number_or(k, *fallback, spec_of(spec)) : s.number(k, spec_of(spec));
  });
}

int api_integer(const csc_config* c, const char* key, const std::int64_t* fallback, const csc_number_spec* spec,
                std::int64_t* out) {
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    *out = fallback ? s.integer_or(k, static_cast<long>(*fallback), spec_of(spec)) : s.integer(k, spec_of(spec));
  });
}

int api_boolean(const csc_config* c, const char* key, const std::int32_t* fallback, const char* doc, std::int32_t* out) {
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    const config::KeySpec ks{str_or_empty(doc)};
    *out = (fallback ? s.boolean_or(k, *fallback != 0, ks) : s.boolean(k, ks)) ? 1 : 0;
  });
}

int api_text(const csc_config* c, const char* key, const char* fallback, const char* doc, char* out, std::size_t capacity) {
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    const config::KeySpec ks{str_or_empty(doc)};
    const std::string v = fallback ? s.text_or(k, fallback, ks) : s.text(k, ks);
    if (out == nullptr || v.size() + 1 > capacity)
      s.fail(k, "is longer than the driver accepts (" + std::to_string(capacity == 0 ? 0 : capacity - 1) + " bytes)");
    std::memcpy(out, v.c_str(), v.size() + 1);
  });
}

int api_choice(const csc_config* c, const char* key, const char* fallback, const char* const* choices, std::size_t n,
               const char* doc, std::size_t* out_index) {
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    std::vector<std::string> list;
    for (std::size_t i = 0; i < n; ++i) list.emplace_back(str_or_empty(choices[i]));
    const config::KeySpec ks{str_or_empty(doc)};
    const std::string v = fallback ? s.choice_or(k, fallback, list, ks) : s.choice(k, list, ks);
    const auto it = std::find(list.begin(), list.end(), v);
    if (it == list.end()) s.fail(k, "the driver's default '" + v + "' is not one of its choices");
    *out_index = static_cast<std::size_t>(it - list.begin());
  });
}

int api_numbers(const csc_config* c, const char* key, const csc_number_spec* spec, std::size_t min_count,
                std::size_t max_count, double* out, std::size_t* count) {
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    const std::vector<double> v = s.numbers(k, spec_of(spec), min_count, max_count);
    std::copy(v.begin(), v.end(), out);
    *count = v.size();
  });
}

int api_rows(const csc_config* c, const char* key, std::size_t columns, const char* row_form, const char* unit,
             const char* constraint, const char* doc, std::int32_t required, double* out, std::size_t max_rows,
             std::size_t* rows) {
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    const config::RowsSpec rs{str_or_empty(row_form), str_or_empty(unit), str_or_empty(constraint), str_or_empty(doc)};
    const auto v = s.rows(k, columns, rs, required != 0);
    if (v.size() > max_rows)
      s.fail(k, "has " + std::to_string(v.size()) + " rows; the driver accepts at most " + std::to_string(max_rows));
    for (std::size_t i = 0; i < v.size(); ++i) std::copy(v[i].begin(), v[i].end(), out + i * columns);
    *rows = v.size();
  });
}

int api_section(const csc_config* c, const char* key, std::int32_t required, const char* doc, const csc_config** out) {
  *out = nullptr;
  const HostConfig* h = host_of(c);
  return guarded(c, key, [&](const config::Section& s, const std::string& k) {
    const config::KeySpec ks{str_or_empty(doc)};
    std::optional<config::Section> sub;
    if (required != 0)
      sub = s.section(k, ks);
    else
      sub = s.optional_section(k, ks);
    if (!sub) return;
    h->scope->children.push_back(HostConfig{*sub, h->scope});
    *out = handle_of(&h->scope->children.back());
  });
}

int api_fail(const csc_config* c, const char* key, const char* problem) {
  guarded(c, key, [&](const config::Section& s, const std::string& k) { s.fail(k, str_or_empty(problem)); });
  return -1;
}

int api_fail_row(const csc_config* c, const char* key, std::size_t row, const char* problem) {
  guarded(c, key, [&](const config::Section& s, const std::string& k) { s.fail_row(k, row, str_or_empty(problem)); });
  return -1;
}

void api_log(std::int32_t level, const char* message) {
  static const char* const kLevel[] = {"debug", "info", "warning", "error"};
  std::fprintf(stderr, "device plugin [%s]: %s\n", kLevel[std::clamp(level, 0, 3)], str_or_empty(message));
}

csc_host_api make_host_api(const DeviceContext& ctx) {
  csc_host_api a{};
  a.abi_version = CSC_DEVICE_ABI_VERSION;
  a.struct_size = sizeof(csc_host_api);
  a.role = nullptr;  // set by the caller (points into ctx.role)
  a.period_ns = ctx.period_ns;
  a.has = api_has;
  a.number = api_number;
  a.integer = api_integer;
  a.boolean = api_boolean;
  a.text = api_text;
  a.choice = api_choice;
  a.numbers = api_numbers;
  a.rows = api_rows;
  a.section = api_section;
  a.fail = api_fail;
  a.fail_row = api_fail_row;
  a.log = api_log;
  return a;
}

// ---------------------------------------------------------------------------------------
// Finding and loading the library.

bool is_plain_name(const std::string& n) {
  return !n.empty() && std::all_of(n.begin(), n.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.';
  });
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? "(none)" : s;
}

struct Loaded {
  std::mutex mutex;
  std::map<std::string, DevicePlugin> by_path;
};
Loaded& loaded() {
  static Loaded l;
  return l;
}

}  // namespace

const DevicePlugin& load_device_plugin(const std::string& name, const config::Section& cfg, const std::string& key) {
  // Resolve the file first (outside the lock: only the map needs it).
  std::string file;
  std::string searched;
  if (name.find('/') != std::string::npos) {
    fs::path p(name);
    if (p.is_relative()) {
      // Relative to the trial file, like every other path in it.
      const fs::path src(cfg.mark().source);
      std::error_code ec;
      if (!cfg.mark().source.empty() && fs::is_regular_file(src, ec)) p = fs::absolute(src).parent_path() / p;
    }
    file = p.lexically_normal().string();
    std::error_code ec;
    if (!fs::exists(file, ec)) cfg.fail(key, "device plugin library '" + file + "' does not exist");
    if (const std::string why = untrusted_library_reason(file); !why.empty()) cfg.fail(key, "device plugin " + why);
  } else {
    if (!is_plain_name(name))
      cfg.fail(key, "expected a driver name (letters, digits, '_', '-', '.') or a path to a .so; got '" + name + "'");
    const std::string lib = "libcsc_device_" + name + ".so";
    const auto dirs = device_plugin_search_path();
    for (const auto& d : dirs) {
      std::error_code ec;
      const fs::path candidate = fs::path(d) / lib;
      if (fs::is_regular_file(candidate, ec)) {
        file = candidate.string();
        break;
      }
    }
    if (file.empty()) {
      searched = join(dirs);
      file = lib;  // last: the dynamic linker's search (LD_LIBRARY_PATH, ld.so.cache)
    }
  }

  Loaded& l = loaded();
  std::lock_guard<std::mutex> lock(l.mutex);
  if (auto it = l.by_path.find(file); it != l.by_path.end()) return it->second;

  dlerror();
  void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = dlerror();
    if (!searched.empty())
      cfg.fail(key, "device plugin '" + name + "': no " + file + " in " + searched +
                        " ($CSC_DEVICE_PLUGIN_PATH, then next to the executable), nor on the dynamic linker's path (" +
                        (why ? why : "dlopen failed") + ")");
    cfg.fail(key, "device plugin '" + name + "': cannot load " + file + ": " + (why ? why : "dlopen failed"));
  }
  // Never dlclosed: see the header.
  auto* version_fn = reinterpret_cast<csc_device_plugin_abi_version_fn>(dlsym(handle, "csc_device_plugin_abi_version"));
  auto* get_fn = reinterpret_cast<csc_device_plugin_get_fn>(dlsym(handle, "csc_device_plugin_get"));
  if (version_fn == nullptr || get_fn == nullptr)
    cfg.fail(key, "'" + file + "' is not a csc-teleop device plugin: it does not export " +
                      (version_fn == nullptr ? "csc_device_plugin_abi_version" : "csc_device_plugin_get"));
  const std::uint32_t version = version_fn();
  if (version < CSC_DEVICE_ABI_MIN_VERSION || version > CSC_DEVICE_ABI_VERSION)
    cfg.fail(key, "device plugin '" + file + "' was built for device ABI version " + std::to_string(version) +
                      "; this runtime loads versions " + std::to_string(CSC_DEVICE_ABI_MIN_VERSION) + " to " +
                      std::to_string(CSC_DEVICE_ABI_VERSION) +
                      " (rebuild the driver against this csc-teleop's csc_teleop/device_plugin.h)");
  const csc_device_plugin* t = get_fn();
  if (t == nullptr) cfg.fail(key, "device plugin '" + file + "' returned no function table");
  // Members are only appended: a table is complete for its version if it holds that version's
  // members; the host reads no further than the driver's struct_size.
  const std::size_t needed = t->abi_version >= 2 ? sizeof(csc_device_plugin) : CSC_DEVICE_PLUGIN_V1_SIZE;
  if (t->abi_version != version || t->struct_size < needed)
    cfg.fail(key, "device plugin '" + file + "': its function table is of ABI version " +
                      std::to_string(t->abi_version) + ", " + std::to_string(t->struct_size) +
                      " bytes; expected version " + std::to_string(version) + " (the library's), " +
                      std::to_string(needed) + " bytes");
  DevicePlugin loaded_plugin{file, version, {}};
  std::memcpy(&loaded_plugin.table, t, std::min<std::size_t>(t->struct_size, sizeof(csc_device_plugin)));
  if (version < 2) loaded_plugin.table.wait_servo_tick = nullptr;  // absent from a version-1 table
  loaded_plugin.table.struct_size = static_cast<std::uint32_t>(sizeof(csc_device_plugin));
  t = &loaded_plugin.table;
  const char* missing = nullptr;
  if (t->create == nullptr) missing = "create";
  else if (t->start == nullptr) missing = "start";
  else if (t->read == nullptr) missing = "read";
  else if (t->write == nullptr) missing = "write";
  else if (t->zero_output == nullptr) missing = "zero_output";
  else if (t->destroy == nullptr) missing = "destroy";
  if (missing) cfg.fail(key, "device plugin '" + file + "' has no '" + missing + "' function");
  return l.by_path.emplace(file, loaded_plugin).first->second;
}

namespace {

// ---------------------------------------------------------------------------------------
// A driver behind the Device seam.

class PluginDevice final : public Device {
 public:
  PluginDevice(const DevicePlugin& plugin, csc_device* dev, DeviceInfo info)
      : plugin_(plugin), t_(plugin.table), dev_(dev), info_(std::move(info)) {}
  ~PluginDevice() override {
    t_.zero_output(dev_);
    if (opened_ && t_.close) t_.close(dev_);
    t_.destroy(dev_);
  }
  PluginDevice(const PluginDevice&) = delete;
  PluginDevice& operator=(const PluginDevice&) = delete;

  const DeviceInfo& info() const noexcept override { return info_; }

  void connect() override {
    if (t_.open == nullptr || opened_) return;
    char err[1024] = {0};
    if (t_.open(dev_, err, sizeof err) != 0)
      throw DeviceOpenError("device plugin '" + info_.type + "' (" + plugin_.path +
                            "): open failed: " + (err[0] ? err : "no reason given"));
    opened_ = true;
  }

  void start(std::int64_t t0_ns) override {
    char err[1024] = {0};
    if (t_.start(dev_, t0_ns, err, sizeof err) != 0)
      throw DeviceOpenError("device plugin '" + info_.type + "' (" + plugin_.path +
                            "): start failed: " + (err[0] ? err : "no reason given"));
  }

  void read(std::int64_t now_ns, DeviceState& out) noexcept override {
    csc_device_state s{};
    s.ok = 1;
    const int rc = t_.read(dev_, now_ns, &s);
    out = DeviceState{};
    out.t_ns = s.t_ns;
    bool finite = true;
    for (int j = 0; j < kMaxJoints; ++j) {
      const auto k = static_cast<std::size_t>(j);
      out.position[k] = s.position[j];
      out.velocity[k] = s.velocity[j];
      out.force[k] = s.force[j];
      if (j < info_.dof)
        finite = finite && std::isfinite(s.position[j]) && std::isfinite(s.velocity[j]) && std::isfinite(s.force[j]);
    }
    out.button = s.button != 0;
    out.clutch = s.clutch != 0;
    // A driver's NaN never reaches the law as a valid state.
    out.ok = rc == 0 && s.ok != 0 && finite;
  }

  void write(std::int64_t now_ns, const double* command) noexcept override {
    double u[CSC_DEVICE_MAX_JOINTS] = {0};
    for (int j = 0; j < info_.dof; ++j) {
      const double lim = info_.command_limit[static_cast<std::size_t>(j)];
      u[j] = std::isfinite(command[j]) ? std::clamp(command[j], -lim, lim) : 0.0;
    }
    t_.write(dev_, now_ns, u, info_.dof);
  }

  void zero_output() noexcept override { t_.zero_output(dev_); }

  std::int64_t servo_period_ns() const noexcept override { return servo_period_ns_; }

  TickWait wait_servo_tick(std::int64_t timeout_at_ns, ServoTick& tick) noexcept override {
    if (servo_period_ns_ <= 0) return TickWait::Fault;
    csc_servo_tick c{};
    const int rc = t_.wait_servo_tick(dev_, timeout_at_ns, &c);
    if (rc == CSC_SERVO_TICK) {
      tick.index = c.index;
      tick.t_ns = c.t_ns;
      return TickWait::Tick;
    }
    return rc == CSC_SERVO_TIMEOUT ? TickWait::Timeout : TickWait::Fault;
  }

  /// The servo clock the driver described (0: none, or the table has no wait_servo_tick).
  void set_servo_period_ns(std::int64_t ns) noexcept { servo_period_ns_ = t_.wait_servo_tick ? ns : 0; }

 private:
  const DevicePlugin& plugin_;
  const csc_device_plugin& t_;
  csc_device* dev_;
  DeviceInfo info_;
  bool opened_ = false;
  std::int64_t servo_period_ns_ = 0;
};

DeviceInfo info_of(const csc_device_info& c, const csc_device_plugin& t, const config::Section& cfg,
                   const std::string& file) {
  auto refuse = [&](const std::string& what) {
    cfg.fail("plugin", "device plugin '" + file + "' describes its device wrongly: " + what);
  };
  if (c.dof < 1 || c.dof > kMaxJoints)
    refuse("dof " + std::to_string(c.dof) + ", expected 1 to " + std::to_string(kMaxJoints));
  DeviceInfo i;
  i.type = t.type ? t.type : "plugin";
  i.dof = c.dof;
  switch (c.command_unit) {
    case CSC_COMMAND_FORCE_N: i.unit = CommandUnit::Force_N; break;
    case CSC_COMMAND_TORQUE_NM: i.unit = CommandUnit::Torque_Nm; break;
    case CSC_COMMAND_VOLTAGE_V: i.unit = CommandUnit::Voltage_V; break;
    default: refuse("command_unit " + std::to_string(c.command_unit) + " is none of enum csc_command_unit");
  }
  if (c.position_unit != CSC_POSITION_RAD && c.position_unit != CSC_POSITION_M)
    refuse("position_unit " + std::to_string(c.position_unit) + " is none of enum csc_position_unit");
  i.position_unit = c.position_unit == CSC_POSITION_M ? "m" : "rad";
  for (int j = 0; j < c.dof; ++j) {
    const double lim = c.command_limit[j];
    if (!(std::isfinite(lim) && lim > 0))
      refuse("command_limit[" + std::to_string(j) + "] = " + std::to_string(lim) + ", expected a finite value > 0");
    i.command_limit[static_cast<std::size_t>(j)] = lim;
  }
  if (c.command_timeout_ns < 0) refuse("command_timeout_ns < 0");
  if (c.servo_period_ns < 0) refuse("servo_period_ns < 0");
  if (c.servo_period_ns > 0 && t.wait_servo_tick == nullptr)
    refuse("servo_period_ns " + std::to_string(c.servo_period_ns) + " without a wait_servo_tick function");
  i.command_timeout_ns = c.command_timeout_ns;
  i.has_force_sensor = c.has_force_sensor != 0;
  i.has_button = c.has_button != 0;
  i.has_clutch = c.has_clutch != 0;
  return i;
}

}  // namespace

std::unique_ptr<Device> make_plugin_device(const config::Section& cfg, const DeviceContext& ctx) {
  const std::string name = cfg.path(
      "plugin", {"driver library: a name N (libcsc_device_N.so in $CSC_DEVICE_PLUGIN_PATH, then "
                 "<executable>/../lib/csc_teleop/devices, then the dynamic linker's path) or a path to a .so "
                 "inside one of those directories (relative: to the trial file)"});
  const DevicePlugin& plugin = load_device_plugin(name, cfg, "plugin");
  const csc_device_plugin& t = plugin.table;

  CreateScope scope;
  const HostConfig root{cfg, &scope};
  csc_host_api api = make_host_api(ctx);
  api.role = ctx.role.c_str();
  csc_device_info ci{};
  char err[1024] = {0};
  csc_device* dev = t.create(&api, handle_of(&root), &ci, err, sizeof err);
  if (scope.error) {
    if (dev) t.destroy(dev);
    std::rethrow_exception(scope.error);
  }
  if (dev == nullptr)
    cfg.fail("plugin", "device plugin '" + plugin.path + "' refused its configuration: " +
                           (err[0] ? err : "no reason given"));
  std::unique_ptr<Device> out;
  try {
    DeviceInfo info = info_of(ci, t, cfg, plugin.path);
    if (t.set_command_timeout != nullptr) {
      const double timeout_s = cfg.number_or(
          "command_timeout_s", static_cast<double>(info.command_timeout_ns) * 1e-9,
          {"s", 0, 60, false,
           "the device's watchdog: with no command for this long it zeroes its output by itself (default: the "
           "driver's); 0: none"});
      const auto ns = static_cast<std::int64_t>(std::llround(timeout_s * 1e9));
      if (t.set_command_timeout(dev, ns) != 0)
        cfg.fail("command_timeout_s", "the driver '" + plugin.path + "' refused a watchdog of " +
                                          std::to_string(timeout_s) + " s");
      info.command_timeout_ns = ns;
    }
    auto d = std::make_unique<PluginDevice>(plugin, dev, std::move(info));
    d->set_servo_period_ns(ci.servo_period_ns);
    out = std::move(d);
  } catch (...) {
    t.destroy(dev);
    throw;
  }
  return out;
}

}  // namespace csc::device

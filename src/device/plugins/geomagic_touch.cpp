// libcsc_device_geomagic_touch.so: a Geomagic Touch / Phantom Omni on the OpenHaptics HD API.
//
//   device:
//     type: plugin
//     plugin: geomagic_touch
//     axis: x                 # the tip axis the 1-DOF device uses (x, y, z of the HD frame)
//     offset_m: 0.15          # x_device = offset_m ± tip[axis] (mm → m)
//     force_limit_N: 3.3      # ≤ the device's HD_NOMINAL_MAX_FORCE (checked at open)
//
// libHD.so is loaded when the node opens the device (not when a trial file is checked), so the
// driver builds everywhere and a machine without OpenHaptics gets a clear error (exit 7).
// OpenHaptics runs its servo loop in its own scheduler thread: the driver schedules one
// asynchronous callback at the node's rate (hdSetSchedulerRate) that, in one HD frame, reads
// the tip position, velocity and buttons and writes the force the node last commanded, and
// hands the state to the node through a sequence lock (no lock, no allocation on either side).
// That callback is the device's servo clock: `loop_clock: device` makes it pace the node's loop
// (wait_servo_tick, a futex woken by each callback).
//
// Safety: the callback writes zero force when the node has not commanded for
// command_timeout_s (the driver's watchdog: OpenHaptics has none), and after a frame error
// (the fault is then reported in the state). close() zeroes, lets one frame write it, stops the
// scheduler, unschedules the callback and disables the device, in that order.
//
// Button 1 of the stylus is the deadman (DeviceState::button), button 2 the clutch.
// Not tested against a real device here: the tests run it against a fake libHD.so that
// records the calls it receives (tests/fake_vendor/fake_hd.c).
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <climits>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <memory>
#include <stdexcept>
#include <string>

#include "csc_teleop/device_plugin.hpp"
#include "device/plugins/vendor_library.hpp"

namespace {

// The subset of the HD API used (hd.h, hdDefines.h of OpenHaptics 3.x, as documented).
namespace hd {
using HHD = unsigned int;
using HDenum = unsigned int;
using HDerror = unsigned int;
using HDCallbackCode = unsigned int;
using HDSchedulerHandle = unsigned long;
using HDushort = unsigned short;
using HDulong = unsigned long;
struct HDErrorInfo {
  HDerror errorCode;
  int internalErrorCode;
  HHD hHD;
};
using Callback = HDCallbackCode (*)(void*);
constexpr HHD kInvalidHandle = 0xFFFFFFFFu;
constexpr HDerror kSuccess = 0x0000;
constexpr HDenum kCurrentButtons = 0x2000;   // HD_CURRENT_BUTTONS (int)
constexpr HDenum kCurrentPosition = 0x2050;  // HD_CURRENT_POSITION (3 doubles, mm)
constexpr HDenum kCurrentVelocity = 0x2051;  // HD_CURRENT_VELOCITY (3 doubles, mm/s)
constexpr HDenum kNominalMaxForce = 0x2603;  // HD_NOMINAL_MAX_FORCE (double, N)
constexpr HDenum kCurrentForce = 0x2700;     // HD_CURRENT_FORCE (3 doubles, N)
constexpr HDenum kForceOutput = 0x4000;      // HD_FORCE_OUTPUT (hdEnable capability)
constexpr HDCallbackCode kCallbackDone = 0, kCallbackContinue = 1;
constexpr HDushort kMaxSchedulerPriority = 0xffff;  // HD_MAX_SCHEDULER_PRIORITY: the servo loop
constexpr int kButton1 = 1 << 0, kButton2 = 1 << 1;

struct Api {
  HHD (*hdInitDevice)(const char*);
  void (*hdDisableDevice)(HHD);
  void (*hdMakeCurrentDevice)(HHD);
  HDErrorInfo (*hdGetError)();
  const char* (*hdGetErrorString)(HDerror);
  void (*hdEnable)(HDenum);
  void (*hdSetSchedulerRate)(HDulong);
  HDSchedulerHandle (*hdScheduleAsynchronous)(Callback, void*, HDushort);
  void (*hdUnschedule)(HDSchedulerHandle);
  void (*hdStartScheduler)();
  void (*hdStopScheduler)();
  void (*hdBeginFrame)(HHD);
  void (*hdEndFrame)(HHD);
  void (*hdGetDoublev)(HDenum, double*);
  void (*hdGetIntegerv)(HDenum, int*);
  void (*hdSetDoublev)(HDenum, const double*);

  explicit Api(const csc::device::vendor::Library& l)
      : hdInitDevice(l.function<decltype(hdInitDevice)>("hdInitDevice")),
        hdDisableDevice(l.function<decltype(hdDisableDevice)>("hdDisableDevice")),
        hdMakeCurrentDevice(l.function<decltype(hdMakeCurrentDevice)>("hdMakeCurrentDevice")),
        hdGetError(l.function<decltype(hdGetError)>("hdGetError")),
        hdGetErrorString(l.function<decltype(hdGetErrorString)>("hdGetErrorString")),
        hdEnable(l.function<decltype(hdEnable)>("hdEnable")),
        hdSetSchedulerRate(l.function<decltype(hdSetSchedulerRate)>("hdSetSchedulerRate")),
        hdScheduleAsynchronous(l.function<decltype(hdScheduleAsynchronous)>("hdScheduleAsynchronous")),
        hdUnschedule(l.function<decltype(hdUnschedule)>("hdUnschedule")),
        hdStartScheduler(l.function<decltype(hdStartScheduler)>("hdStartScheduler")),
        hdStopScheduler(l.function<decltype(hdStopScheduler)>("hdStopScheduler")),
        hdBeginFrame(l.function<decltype(hdBeginFrame)>("hdBeginFrame")),
        hdEndFrame(l.function<decltype(hdEndFrame)>("hdEndFrame")),
        hdGetDoublev(l.function<decltype(hdGetDoublev)>("hdGetDoublev")),
        hdGetIntegerv(l.function<decltype(hdGetIntegerv)>("hdGetIntegerv")),
        hdSetDoublev(l.function<decltype(hdSetDoublev)>("hdSetDoublev")) {}
};
}  // namespace hd

using csc::device::vendor::monotonic_ns;

struct Settings {
  std::string library, device_name;
  int axis = 0;
  double sign = 1, offset_m = 0, force_limit_N = 3.3;
  std::int64_t period_ns = 1'000'000;
};

class GeomagicTouch final : public csc::plugin::Driver {
 public:
  explicit GeomagicTouch(Settings s) : s_(std::move(s)) {}
  ~GeomagicTouch() override { close(); }

  void open() override {
    lib_ = std::make_unique<csc::device::vendor::Library>(
        s_.library, "the OpenHaptics HD library",
        "install OpenHaptics and the Touch device driver, or give its path in `library:`");
    api_ = std::make_unique<hd::Api>(*lib_);
    const char* name = s_.device_name.empty() ? nullptr : s_.device_name.c_str();  // null: HD_DEFAULT_DEVICE
    handle_ = api_->hdInitDevice(name);
    check("hdInitDevice(" + (name ? s_.device_name : std::string("default device")) + ")");
    if (handle_ == hd::kInvalidHandle) throw std::runtime_error("hdInitDevice returned no device");
    api_->hdMakeCurrentDevice(handle_);
    double nominal = 0;
    api_->hdGetDoublev(hd::kNominalMaxForce, &nominal);
    check("hdGetDoublev(HD_NOMINAL_MAX_FORCE)");
    if (nominal > 0 && s_.force_limit_N > nominal)
      throw std::runtime_error("force_limit_N " + std::to_string(s_.force_limit_N) +
                               " N exceeds the device's nominal maximum force " + std::to_string(nominal) + " N");
    api_->hdEnable(hd::kForceOutput);
    check("hdEnable(HD_FORCE_OUTPUT)");
    api_->hdSetSchedulerRate(static_cast<hd::HDulong>(1'000'000'000 / s_.period_ns));
    check("hdSetSchedulerRate");
    callback_ = api_->hdScheduleAsynchronous(&GeomagicTouch::servo, this, hd::kMaxSchedulerPriority);
    check("hdScheduleAsynchronous");
    scheduled_ = true;
    api_->hdStartScheduler();
    check("hdStartScheduler");
    running_.store(true, std::memory_order_release);
  }

  void start(std::int64_t /*t0_ns*/) override {
    if (!running_) throw std::runtime_error("the device is not open");
    command_.store(0.0, std::memory_order_relaxed);
    last_write_ns_.store(monotonic_ns(), std::memory_order_relaxed);
  }

  bool read(std::int64_t /*now_ns*/, csc_device_state& out) noexcept override {
    Snapshot s;
    load(s);
    out.t_ns = s.t_ns;
    out.position[0] = s_.offset_m + s_.sign * s.position_mm * 1e-3;
    out.velocity[0] = s_.sign * s.velocity_mm_s * 1e-3;
    out.button = (s.buttons & hd::kButton1) ? 1 : 0;
    out.clutch = (s.buttons & hd::kButton2) ? 1 : 0;
    out.ok = (s.ok && !fault_.load(std::memory_order_relaxed)) ? 1 : 0;
    return out.ok != 0;
  }

  void write(std::int64_t /*now_ns*/, const double* command, int n) noexcept override {
    double f = n > 0 && std::isfinite(command[0]) ? command[0] : 0.0;
    f = std::fmax(-s_.force_limit_N, std::fmin(s_.force_limit_N, f));
    command_.store(f, std::memory_order_relaxed);
    // The servo thread's clock: the watchdog compares against its own callback times.
    last_write_ns_.store(monotonic_ns(), std::memory_order_release);
  }

  void zero_output() noexcept override { command_.store(0.0, std::memory_order_release); }

  bool set_command_timeout(std::int64_t timeout_ns) override {
    timeout_ns_ = timeout_ns;
    return true;
  }

  int wait_servo_tick(std::int64_t timeout_at_ns, csc_servo_tick& tick) noexcept override {
    while (true) {
      const std::uint32_t seq = tick_word_.load(std::memory_order_acquire);
      const std::uint64_t index = ticks_.load(std::memory_order_acquire);
      if (index != returned_ && index > 0) {
        returned_ = index;
        tick.index = index;
        tick.t_ns = last_tick_ns_.load(std::memory_order_relaxed);
        return CSC_SERVO_TICK;
      }
      if (fault_.load(std::memory_order_relaxed) || !running_.load(std::memory_order_acquire)) return CSC_SERVO_FAULT;
      if (monotonic_ns() >= timeout_at_ns) return CSC_SERVO_TIMEOUT;
      timespec ts;
      ts.tv_sec = timeout_at_ns / 1'000'000'000;
      ts.tv_nsec = timeout_at_ns % 1'000'000'000;
      // Sleeps while the word is unchanged: a callback in between changes it and the call
      // returns at once (no lost wake-up). CLOCK_MONOTONIC, absolute.
      syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&tick_word_), FUTEX_WAIT_BITSET_PRIVATE, seq, &ts, nullptr,
              FUTEX_BITSET_MATCH_ANY);
    }
  }

  void close() noexcept override {
    if (!api_) return;
    if (running_) {
      // Let one frame write zero force before the scheduler stops (bounded: 20 ms).
      command_.store(0.0, std::memory_order_release);
      last_write_ns_.store(monotonic_ns(), std::memory_order_release);
      zero_requested_.store(true, std::memory_order_release);
      const std::int64_t until = monotonic_ns() + 20'000'000;
      while (!zero_written_.load(std::memory_order_acquire) && monotonic_ns() < until) {
        timespec ts{0, 200'000};
        nanosleep(&ts, nullptr);
      }
      api_->hdStopScheduler();
      running_.store(false, std::memory_order_release);
    }
    if (scheduled_) {
      api_->hdUnschedule(callback_);
      scheduled_ = false;
    }
    if (handle_ != hd::kInvalidHandle) {
      api_->hdDisableDevice(handle_);
      handle_ = hd::kInvalidHandle;
    }
    // Wake a loop still waiting for a tick: it sees running_ false.
    tick_word_.fetch_add(1, std::memory_order_release);
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&tick_word_), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr, nullptr, 0);
    api_.reset();
  }

 private:
  struct Snapshot {
    std::int64_t t_ns = 0;
    double position_mm = 0, velocity_mm_s = 0;
    int buttons = 0;
    bool ok = false;
  };

  // The servo loop: OpenHaptics' scheduler thread, once per tick.
  static hd::HDCallbackCode servo(void* self) noexcept { return static_cast<GeomagicTouch*>(self)->frame(); }

  hd::HDCallbackCode frame() noexcept {
    const std::int64_t now = monotonic_ns();
    const hd::Api& a = *api_;
    a.hdBeginFrame(handle_);
    double p[3] = {0, 0, 0}, v[3] = {0, 0, 0};
    int buttons = 0;
    a.hdGetDoublev(hd::kCurrentPosition, p);
    a.hdGetDoublev(hd::kCurrentVelocity, v);
    a.hdGetIntegerv(hd::kCurrentButtons, &buttons);
    double f[3] = {0, 0, 0};
    const bool zero = zero_requested_.load(std::memory_order_acquire);
    const std::int64_t last = last_write_ns_.load(std::memory_order_acquire);
    const bool expired = timeout_ns_ > 0 && now - last > timeout_ns_;
    if (!zero && !expired && !fault_.load(std::memory_order_relaxed))
      f[s_.axis] = s_.sign * command_.load(std::memory_order_relaxed);
    a.hdSetDoublev(hd::kCurrentForce, f);
    a.hdEndFrame(handle_);
    const hd::HDErrorInfo e = a.hdGetError();
    if (e.errorCode != hd::kSuccess) fault_.store(true, std::memory_order_relaxed);
    if (zero) zero_written_.store(true, std::memory_order_release);
    store(Snapshot{now, p[s_.axis], v[s_.axis], buttons, e.errorCode == hd::kSuccess});
    last_tick_ns_.store(now, std::memory_order_relaxed);
    ticks_.fetch_add(1, std::memory_order_release);
    tick_word_.fetch_add(1, std::memory_order_release);
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&tick_word_), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr, nullptr, 0);
    // After a device error the callback keeps running with zero force (the state says fault).
    return hd::kCallbackContinue;
  }

  // Sequence lock: the servo thread writes, the node's loop reads (retrying while a write is
  // in progress; bounded, the writer holds it for a few stores).
  void store(const Snapshot& s) noexcept {
    const std::uint32_t q = seq_.load(std::memory_order_relaxed);
    seq_.store(q + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    t_ns_.store(s.t_ns, std::memory_order_relaxed);
    pos_.store(s.position_mm, std::memory_order_relaxed);
    vel_.store(s.velocity_mm_s, std::memory_order_relaxed);
    buttons_.store(s.buttons, std::memory_order_relaxed);
    ok_.store(s.ok, std::memory_order_relaxed);
    seq_.store(q + 2, std::memory_order_release);
  }
  void load(Snapshot& s) const noexcept {
    for (int attempt = 0; attempt < 64; ++attempt) {
      const std::uint32_t q0 = seq_.load(std::memory_order_acquire);
      if (q0 & 1u) continue;
      s.t_ns = t_ns_.load(std::memory_order_relaxed);
      s.position_mm = pos_.load(std::memory_order_relaxed);
      s.velocity_mm_s = vel_.load(std::memory_order_relaxed);
      s.buttons = buttons_.load(std::memory_order_relaxed);
      s.ok = ok_.load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == q0) return;
    }
    s.ok = false;  // never a torn state: a fault for this period
  }

  // Fails with the HD error the last call left, if any.
  void check(const std::string& call) {
    const hd::HDErrorInfo e = api_->hdGetError();
    if (e.errorCode == hd::kSuccess) return;
    char code[64];
    std::snprintf(code, sizeof code, " (HD error 0x%04x, internal %d)", e.errorCode, e.internalErrorCode);
    const char* text = api_->hdGetErrorString(e.errorCode);
    throw std::runtime_error(call + " failed: " + (text ? text : "unknown error") + code);
  }

  Settings s_;
  std::unique_ptr<csc::device::vendor::Library> lib_;
  std::unique_ptr<hd::Api> api_;
  hd::HHD handle_ = hd::kInvalidHandle;
  hd::HDSchedulerHandle callback_ = 0;
  bool scheduled_ = false;
  std::atomic<bool> running_{false};  // read by the loop thread in wait_servo_tick
  std::int64_t timeout_ns_ = 100'000'000;

  std::atomic<double> command_{0.0};
  std::atomic<std::int64_t> last_write_ns_{0};
  std::atomic<bool> zero_requested_{false}, zero_written_{false}, fault_{false};
  std::atomic<std::uint32_t> seq_{0};
  std::atomic<std::int64_t> t_ns_{0};
  std::atomic<double> pos_{0.0}, vel_{0.0};
  std::atomic<int> buttons_{0};
  std::atomic<bool> ok_{false};
  std::atomic<std::uint64_t> ticks_{0};
  std::atomic<std::int64_t> last_tick_ns_{0};
  std::atomic<std::uint32_t> tick_word_{0};  // the futex word the loop sleeps on
  std::uint64_t returned_ = 0;               // index of the last tick wait_servo_tick returned
};
static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t), "a futex word is 32 bits");

csc::plugin::Driver* create_geomagic_touch(const csc::plugin::Config& cfg, csc_device_info& info) {
  using N = csc::plugin::NumberSpec;
  Settings s;
  s.library = csc::device::vendor::library_key(cfg, "library", "libHD.so", "the OpenHaptics HD library");
  s.device_name = cfg.text_or("device_name", "", {"hdInitDevice's device name (\"\": the default device)"});
  const std::string axis = cfg.choice_or("axis", "x", {"x", "y", "z"}, {"tip axis of the HD frame the joint follows"});
  s.axis = axis == "x" ? 0 : axis == "y" ? 1 : 2;
  s.sign = cfg.boolean_or("invert", false, {"true: the joint's positive direction is the axis' negative one"}) ? -1.0
                                                                                                              : 1.0;
  s.offset_m = cfg.number_or("offset_m", 0.0, N{"m", -10, 10, false, "joint position at the tip's origin"});
  s.force_limit_N = cfg.number_or(
      "force_limit_N", 3.3, N{"N", 0, 20, true, "force saturation (Touch: 3.3 N peak); ≤ HD_NOMINAL_MAX_FORCE at open"});
  s.period_ns = cfg.host().period_ns;
  if (s.period_ns <= 0 || 1'000'000'000 % s.period_ns != 0)
    cfg.fail("library", "the node's period " + std::to_string(s.period_ns) +
                            " ns is no whole number of scheduler ticks per second (hdSetSchedulerRate takes Hz)");
  info.dof = 1;
  info.command_unit = CSC_COMMAND_FORCE_N;
  info.position_unit = CSC_POSITION_M;
  info.has_force_sensor = 0;
  info.has_button = 1;
  info.has_clutch = 1;
  info.command_limit[0] = s.force_limit_N;
  info.command_timeout_ns = 100'000'000;
  info.servo_period_ns = s.period_ns;  // the scheduler callback runs at the node's rate
  return new GeomagicTouch(std::move(s));
}

}  // namespace

CSC_DEVICE_PLUGIN("geomagic_touch",
                  "Geomagic Touch / Phantom Omni on the OpenHaptics HD API (libHD.so loaded at open; one tip axis)",
                  create_geomagic_touch)

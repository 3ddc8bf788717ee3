// libcsc_device_quanser_qube_servo2.so: a Quanser Qube-Servo 2 on the Quanser HIL API.
//
//   device:
//     type: plugin
//     plugin: quanser_qube_servo2
//     card_identifier: "0"     # the first Qube on USB
//     voltage_limit_V: 10
//     clock_task: true         # read through a HIL task on the board's clock: loop_clock: device
//
// libhil.so is loaded when the node opens the device, so the driver builds everywhere and a
// machine without the Quanser SDK gets a clear error (exit 7). The joint is the motor (encoder
// 0, counts → rad by counts_per_rev; the encoder is zeroed at open, so the trial starts at 0
// rad), its velocity the board's tachometer (other channel 14000, counts/s), the command the
// motor voltage (analog output 0, saturated at voltage_limit_V); digital output 0 enables the
// amplifier.
//
// Watchdog: the board's own (hil_watchdog_*): its expiration state is 0 V and the amplifier
// disabled; each write reloads it. A reload that finds it expired (the node stopped writing for
// command_timeout_s) makes the driver report a fault: the node goes to its safe state.
//
// Servo clock (clock_task: true): a HIL reader task on hardware clock 0 at the node's rate;
// wait_servo_tick is hil_task_read of one sample, which blocks until the board's clock ticks —
// the board then paces the node, as a QUARC model's sample clock does. hil_task_read cannot
// time out: the node's servo_timeout_s is not enforced while it blocks (a board that stops
// ticking returns an error, reported as a fault). The task buffer overwrites on overflow:
// after an overrun the next read returns the oldest sample still buffered, and missed ticks
// are not visible in the tick index.
//
// Not tested against a real Qube here: the tests run it against a fake libhil.so that records
// the calls it receives (tests/fake_vendor/fake_hil.c).
#include <atomic>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <memory>
#include <stdexcept>
#include <string>

#include "csc_teleop/device_plugin.hpp"
#include "device/plugins/vendor_library.hpp"

namespace {

// The subset of the HIL API used (hil.h, quanser_messages.h of the Quanser SDK, as documented).
namespace hil {
using t_error = int;
using t_card = struct tag_card*;
using t_task = struct tag_task*;
using t_uint32 = unsigned int;
using t_int32 = int;
using t_boolean = char;
using t_double = double;
constexpr int kHardwareClock0 = 0;          // HARDWARE_CLOCK_0
constexpr t_int32 kInfinite = -1;           // INFINITE: a task that runs until stopped
constexpr int kDigitalStateLow = 0;         // DIGITAL_STATE_LOW
constexpr int kBufferOverwriteOnOverflow = 1;  // BUFFER_MODE_OVERWRITE_ON_OVERFLOW
constexpr t_uint32 kMotorEncoder = 0, kMotorVoltage = 0, kAmplifierEnable = 0;
constexpr t_uint32 kTachometer = 14000;     // OTHER_CHANNELS_COUNTS_PER_SECOND + 0

struct Api {
  t_error (*hil_open)(const char*, const char*, t_card*);
  t_error (*hil_close)(t_card);
  t_error (*hil_read_encoder)(t_card, const t_uint32*, t_uint32, t_int32*);
  t_error (*hil_read_other)(t_card, const t_uint32*, t_uint32, t_double*);
  t_error (*hil_write_analog)(t_card, const t_uint32*, t_uint32, const t_double*);
  t_error (*hil_write_digital)(t_card, const t_uint32*, t_uint32, const t_boolean*);
  t_error (*hil_set_encoder_counts)(t_card, const t_uint32*, t_uint32, const t_int32*);
  t_error (*hil_watchdog_set_analog_expiration_state)(t_card, const t_uint32*, t_uint32, const t_double*);
  t_error (*hil_watchdog_set_digital_expiration_state)(t_card, const t_uint32*, t_uint32, const int*);
  t_error (*hil_watchdog_start)(t_card, t_double);
  t_error (*hil_watchdog_reload)(t_card);
  t_error (*hil_watchdog_stop)(t_card);
  t_error (*hil_watchdog_clear)(t_card);
  t_error (*hil_task_create_reader)(t_card, t_uint32, const t_uint32*, t_uint32, const t_uint32*, t_uint32,
                                    const t_uint32*, t_uint32, const t_uint32*, t_uint32, t_task*);
  t_error (*hil_task_set_buffer_overflow_mode)(t_task, int);
  t_error (*hil_task_start)(t_task, int, t_double, t_int32);
  t_error (*hil_task_read)(t_task, t_uint32, t_double*, t_int32*, t_boolean*, t_double*);
  t_error (*hil_task_stop)(t_task);
  t_error (*hil_task_delete)(t_task);
  // quanser_messages.h, in libquanser_common (a dependency of libhil: dlsym finds it there).
  int (*msg_get_error_message)(const char*, t_error, char*, std::size_t);

  explicit Api(const csc::device::vendor::Library& l)
      : hil_open(l.function<decltype(hil_open)>("hil_open")),
        hil_close(l.function<decltype(hil_close)>("hil_close")),
        hil_read_encoder(l.function<decltype(hil_read_encoder)>("hil_read_encoder")),
        hil_read_other(l.function<decltype(hil_read_other)>("hil_read_other")),
        hil_write_analog(l.function<decltype(hil_write_analog)>("hil_write_analog")),
        hil_write_digital(l.function<decltype(hil_write_digital)>("hil_write_digital")),
        hil_set_encoder_counts(l.function<decltype(hil_set_encoder_counts)>("hil_set_encoder_counts")),
        hil_watchdog_set_analog_expiration_state(l.function<decltype(hil_watchdog_set_analog_expiration_state)>(
            "hil_watchdog_set_analog_expiration_state")),
        hil_watchdog_set_digital_expiration_state(l.function<decltype(hil_watchdog_set_digital_expiration_state)>(
            "hil_watchdog_set_digital_expiration_state")),
        hil_watchdog_start(l.function<decltype(hil_watchdog_start)>("hil_watchdog_start")),
        hil_watchdog_reload(l.function<decltype(hil_watchdog_reload)>("hil_watchdog_reload")),
        hil_watchdog_stop(l.function<decltype(hil_watchdog_stop)>("hil_watchdog_stop")),
        hil_watchdog_clear(l.function<decltype(hil_watchdog_clear)>("hil_watchdog_clear")),
        hil_task_create_reader(l.function<decltype(hil_task_create_reader)>("hil_task_create_reader")),
        hil_task_set_buffer_overflow_mode(
            l.function<decltype(hil_task_set_buffer_overflow_mode)>("hil_task_set_buffer_overflow_mode")),
        hil_task_start(l.function<decltype(hil_task_start)>("hil_task_start")),
        hil_task_read(l.function<decltype(hil_task_read)>("hil_task_read")),
        hil_task_stop(l.function<decltype(hil_task_stop)>("hil_task_stop")),
        hil_task_delete(l.function<decltype(hil_task_delete)>("hil_task_delete")),
        msg_get_error_message(l.optional_function<decltype(msg_get_error_message)>("msg_get_error_message")) {}
};
}  // namespace hil

using csc::device::vendor::monotonic_ns;

struct Settings {
  std::string library, card_type, card_identifier;
  double voltage_limit_V = 10, rad_per_count = 0, sign = 1;
  bool clock_task = false;
  std::int64_t period_ns = 1'000'000;
};

class QubeServo2Hil final : public csc::plugin::Driver {
 public:
  explicit QubeServo2Hil(Settings s) : s_(std::move(s)) {}
  ~QubeServo2Hil() override { close(); }

  void open() override {
    lib_ = std::make_unique<csc::device::vendor::Library>(
        s_.library, "the Quanser HIL library", "install the Quanser SDK (QUARC runtime), or give its path in `library:`");
    api_ = std::make_unique<hil::Api>(*lib_);
    check(api_->hil_open(s_.card_type.c_str(), s_.card_identifier.c_str(), &card_),
          "hil_open(" + s_.card_type + ", " + s_.card_identifier + ")");
    const hil::t_int32 zero_counts = 0;
    check(api_->hil_set_encoder_counts(card_, &hil::kMotorEncoder, 1, &zero_counts), "hil_set_encoder_counts");
    const hil::t_double zero_V = 0;
    check(api_->hil_write_analog(card_, &hil::kMotorVoltage, 1, &zero_V), "hil_write_analog");
    if (timeout_ns_ > 0) {
      check(api_->hil_watchdog_set_analog_expiration_state(card_, &hil::kMotorVoltage, 1, &zero_V),
            "hil_watchdog_set_analog_expiration_state");
      check(api_->hil_watchdog_set_digital_expiration_state(card_, &hil::kAmplifierEnable, 1, &hil::kDigitalStateLow),
            "hil_watchdog_set_digital_expiration_state");
    }
  }

  void start(std::int64_t /*t0_ns*/) override {
    if (card_ == nullptr) throw std::runtime_error("the device is not open");
    fault_ = false;
    if (s_.clock_task && task_ == nullptr) {
      check(api_->hil_task_create_reader(card_, 2, nullptr, 0, &hil::kMotorEncoder, 1, nullptr, 0, &hil::kTachometer, 1,
                                         &task_),
            "hil_task_create_reader");
      check(api_->hil_task_set_buffer_overflow_mode(task_, hil::kBufferOverwriteOnOverflow),
            "hil_task_set_buffer_overflow_mode");
      check(api_->hil_task_start(task_, hil::kHardwareClock0, 1e9 / static_cast<double>(s_.period_ns), hil::kInfinite),
            "hil_task_start");
    }
    if (timeout_ns_ > 0 && !watchdog_) {
      check(api_->hil_watchdog_start(card_, static_cast<double>(timeout_ns_) * 1e-9), "hil_watchdog_start");
      watchdog_ = true;
    }
    const hil::t_boolean on = 1;
    check(api_->hil_write_digital(card_, &hil::kAmplifierEnable, 1, &on), "hil_write_digital (amplifier enable)");
    enabled_ = true;
  }

  bool read(std::int64_t now_ns, csc_device_state& out) noexcept override {
    if (!s_.clock_task) {
      hil::t_int32 counts = 0;
      hil::t_double rate = 0;
      if (api_->hil_read_encoder(card_, &hil::kMotorEncoder, 1, &counts) < 0 ||
          api_->hil_read_other(card_, &hil::kTachometer, 1, &rate) < 0)
        fault_ = true;
      counts_ = counts;
      counts_per_s_ = rate;
      sample_ns_ = now_ns;
    }
    out.t_ns = sample_ns_;
    out.position[0] = s_.sign * s_.rad_per_count * static_cast<double>(counts_);
    out.velocity[0] = s_.sign * s_.rad_per_count * counts_per_s_;
    out.ok = fault_ ? 0 : 1;
    return !fault_;
  }

  void write(std::int64_t /*now_ns*/, const double* command, int n) noexcept override {
    double v = n > 0 && std::isfinite(command[0]) ? command[0] : 0.0;
    v = s_.sign * std::fmax(-s_.voltage_limit_V, std::fmin(s_.voltage_limit_V, v));
    if (fault_) v = 0;
    if (api_->hil_write_analog(card_, &hil::kMotorVoltage, 1, &v) < 0) fault_ = true;
    // 1: reloaded in time; 0: it had expired (outputs at their expiration state); < 0: error.
    if (watchdog_ && api_->hil_watchdog_reload(card_) <= 0) fault_ = true;
  }

  void zero_output() noexcept override {
    if (card_ == nullptr) return;
    const hil::t_double zero_V = 0;
    api_->hil_write_analog(card_, &hil::kMotorVoltage, 1, &zero_V);
  }

  bool set_command_timeout(std::int64_t timeout_ns) override {
    timeout_ns_ = timeout_ns;
    return true;
  }

  int wait_servo_tick(std::int64_t /*timeout_at_ns*/, csc_servo_tick& tick) noexcept override {
    if (task_ == nullptr) return CSC_SERVO_FAULT;
    hil::t_int32 counts = 0;
    hil::t_double rate = 0;
    // Blocks until the board's clock delivers the next sample (see the file comment).
    if (api_->hil_task_read(task_, 1, nullptr, &counts, nullptr, &rate) < 0) {
      fault_ = true;
      return CSC_SERVO_FAULT;
    }
    counts_ = counts;
    counts_per_s_ = rate;
    sample_ns_ = monotonic_ns();
    tick.index = ++ticks_;
    tick.t_ns = sample_ns_;
    return CSC_SERVO_TICK;
  }

  void close() noexcept override {
    if (!api_) return;
    if (card_ != nullptr) {
      const hil::t_double zero_V = 0;
      api_->hil_write_analog(card_, &hil::kMotorVoltage, 1, &zero_V);
      if (enabled_) {
        const hil::t_boolean off = 0;
        api_->hil_write_digital(card_, &hil::kAmplifierEnable, 1, &off);
        enabled_ = false;
      }
      if (task_ != nullptr) {
        api_->hil_task_stop(task_);
        api_->hil_task_delete(task_);
        task_ = nullptr;
      }
      if (watchdog_) {
        api_->hil_watchdog_stop(card_);
        api_->hil_watchdog_clear(card_);
        watchdog_ = false;
      }
      api_->hil_close(card_);
      card_ = nullptr;
    }
    api_.reset();
  }

 private:
  void check(hil::t_error e, const std::string& call) {
    if (e >= 0) return;
    char text[512] = {0};
    if (api_->msg_get_error_message == nullptr || api_->msg_get_error_message(nullptr, e, text, sizeof text) < 0)
      std::snprintf(text, sizeof text, "no message for it");
    throw std::runtime_error(call + " failed: " + text + " (HIL error " + std::to_string(e) + ")");
  }

  Settings s_;
  std::unique_ptr<csc::device::vendor::Library> lib_;
  std::unique_ptr<hil::Api> api_;
  hil::t_card card_ = nullptr;
  hil::t_task task_ = nullptr;
  bool watchdog_ = false, enabled_ = false, fault_ = false;
  std::int64_t timeout_ns_ = 100'000'000;
  // The latest sample (the loop thread only).
  hil::t_int32 counts_ = 0;
  double counts_per_s_ = 0;
  std::int64_t sample_ns_ = 0;
  std::uint64_t ticks_ = 0;
};

csc::plugin::Driver* create_qube(const csc::plugin::Config& cfg, csc_device_info& info) {
  using N = csc::plugin::NumberSpec;
  Settings s;
  s.library = csc::device::vendor::library_key(cfg, "library", "libhil.so", "the Quanser HIL library");
  s.card_type = cfg.text_or("card_type", "qube_servo2_usb", {"hil_open's card type"});
  s.card_identifier = cfg.text_or("card_identifier", "0", {"hil_open's card identifier (\"0\": the first board)"});
  s.voltage_limit_V = cfg.number_or("voltage_limit_V", 10.0,
                                    N{"V", 0, 15, true, "saturation of the motor voltage (Qube-Servo 2 amplifier: ±15 V)"});
  const long counts = cfg.integer_or(
      "counts_per_rev", 2048, N{"", 1, 1e9, false, "motor encoder counts per revolution (Qube-Servo 2: 2048 in quadrature)"});
  s.rad_per_count = 2 * M_PI / static_cast<double>(counts);
  s.sign = cfg.boolean_or("invert", false, {"true: positive joint motion is negative encoder counts"}) ? -1.0 : 1.0;
  s.clock_task = cfg.boolean_or(
      "clock_task", false,
      {"read through a HIL task on the board's hardware clock at the node's rate (the board can pace the node: "
       "loop_clock device)"});
  s.period_ns = cfg.host().period_ns;
  info.dof = 1;
  info.command_unit = CSC_COMMAND_VOLTAGE_V;
  info.position_unit = CSC_POSITION_RAD;
  info.command_limit[0] = s.voltage_limit_V;
  info.command_timeout_ns = 100'000'000;
  info.servo_period_ns = s.clock_task ? s.period_ns : 0;
  return new QubeServo2Hil(std::move(s));
}

}  // namespace

CSC_DEVICE_PLUGIN("quanser_qube_servo2",
                  "Quanser Qube-Servo 2 motor on the Quanser HIL API (libhil.so loaded at open; board watchdog, HIL task clock)",
                  create_qube)

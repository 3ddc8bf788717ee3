#include "device/simulated.hpp"

#include <cmath>
#include <stdexcept>

namespace csc::device {

SimulatedDevice::SimulatedDevice(DeviceInfo info, std::int64_t step_ns) : info_(std::move(info)), step_ns_(step_ns) {
  if (step_ns_ <= 0) throw std::invalid_argument("SimulatedDevice: step must be > 0 ns");
  if (info_.dof < 1 || info_.dof > kMaxJoints) throw std::invalid_argument("SimulatedDevice: bad dof");
}

void SimulatedDevice::start(std::int64_t t0_ns) {
  t0_ns_ = t0_ns;
  t_plant_ns_ = t0_ns;
  held_.fill(0.0);
  steps_ = dropped_ = writes_ = nonfinite_ = saturated_ = expiries_ = 0;
  last_write_ns_ = t0_ns;
  expired_ = false;
  reset_physics();
}

void SimulatedDevice::read(std::int64_t now_ns, DeviceState& out) noexcept {
  const std::int64_t horizon = now_ns + step_ns_ / 2;  // half a step of tolerance
  const double h = step_s();
  bool ok = true;
  std::uint64_t n = 0;
  while (t_plant_ns_ + step_ns_ <= horizon) {
    if (n == kMaxStepsPerRead) {
      const std::int64_t skip = (horizon - t_plant_ns_) / step_ns_;
      t_plant_ns_ += skip * step_ns_;
      dropped_ += static_cast<std::uint64_t>(skip);
      ok = false;
      break;
    }
    if (info_.command_timeout_ns > 0 && !expired_ && t_plant_ns_ - last_write_ns_ >= info_.command_timeout_ns) {
      held_.fill(0.0);  // nobody commands the device any more: stop driving it
      expired_ = true;
      ++expiries_;
    }
    advance(static_cast<double>(t_plant_ns_ - t0_ns_) * 1e-9, h, held_);
    t_plant_ns_ += step_ns_;
    ++n;
  }
  steps_ += n;
  // out = DeviceState{} field by field: the whole-struct form compiles to `rep stos`, slow to start.
  out.t_ns = t_plant_ns_;
  out.position.fill(0.0);
  out.velocity.fill(0.0);
  out.force.fill(0.0);
  out.button = out.clutch = false;
  out.ok = true;
  measure(out);
  out.ok = out.ok && ok;
}

void SimulatedDevice::write(std::int64_t now_ns, const double* command) noexcept {
  ++writes_;
  last_write_ns_ = now_ns;
  expired_ = false;
  if (command == nullptr) {
    held_.fill(0.0);
    ++nonfinite_;
    return;
  }
  for (int j = 0; j < info_.dof; ++j) {
    const auto k = static_cast<std::size_t>(j);
    double c = command[j];
    if (!std::isfinite(c)) {
      c = 0.0;
      ++nonfinite_;
    }
    const double lim = info_.command_limit[k];
    if (c > lim) {
      c = lim;
      ++saturated_;
    } else if (c < -lim) {
      c = -lim;
      ++saturated_;
    }
    held_[k] = c;
  }
}

void SimulatedDevice::zero_output() noexcept { held_.fill(0.0); }

}  // namespace csc::device

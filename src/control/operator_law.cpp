#include "control/operator_law.hpp"

#include <algorithm>

#include "config/section.hpp"

namespace csc::control {

OperatorForceMapping read_operator_mapping(const config::Section& s) {
  OperatorForceMapping m;
  const std::string from = s.choice("from", {"position", "sensor"},
                                    {"position: F_m = k_op (x − x0) (Sec 3.4); sensor: the device's force channel"});
  m.from = from == "position" ? OperatorForceMapping::From::Position : OperatorForceMapping::From::Sensor;
  if (m.from == OperatorForceMapping::From::Position) {
    m.k_op = s.number("k_op_N_per_m", {"N/m", 0, 1e5, true, "operator force per metre of device travel"});
    m.x0_m = s.number_or("x0_m", 0.0, {"m", -10, 10, false, "device position of zero force"});
  }
  m.render_gain = s.number_or("render_gain", 1.0, {"", 0, 10, false, "the device renders −render_gain·F_r"});
  return m;
}

EngagementSettings read_engagement(const config::Section& node) {
  EngagementSettings e;
  const auto s = node.optional_section(
      "engagement", {"engagement lifecycle of the operator's device: deadman, clutch, bumpless ramps (absent: always engaged)"});
  if (!s) return e;
  e.enabled = true;
  e.deadman = s->boolean_or("deadman", true, {"couple the hand to the trial only while the device's button is held"});
  e.clutch = s->boolean_or("clutch", false, {"the clutch button lets the hand reposition without moving the remote side"});
  e.align = s->boolean_or("align", false, {"position mapping: the hand's position at each engagement becomes zero force"});
  e.ramp_s = s->number_or("ramp_s", 0.5, {"s", 0, 60, false, "engagement, release and clutch ramp the coupling over this (0: switch)"});
  return e;
}

std::unique_ptr<NodeLaw> make_operator_law(const config::Section& node, int dof) {
  return std::make_unique<OperatorLaw>(read_operator_mapping(node.section("force", {"operator force mapping"})), dof,
                                       read_engagement(node));
}

OperatorLaw::OperatorLaw(OperatorForceMapping m, int dof, EngagementSettings e) : m_(m), dof_(dof), e_(e) {
  x0_.fill(m_.x0_m);
  // Disengaged until the deadman is first pressed; without a lifecycle, always engaged.
  g_ = e_.enabled ? 0.0 : 1.0;
}

void OperatorLaw::check_device(const seam::DeviceInfo& info, const config::Section& node) const {
  if (!e_.enabled) return;
  const config::Section s = node.section("engagement");
  if (e_.deadman && !info.has_button)
    s.fail("deadman", "device '" + info.type + "' has no button to hold; expected deadman: false or a device with a button");
  if (e_.clutch && !info.has_clutch)
    s.fail("clutch", "device '" + info.type + "' has no clutch button; expected clutch: false or a device with one");
}

std::vector<LawCounter> OperatorLaw::counters() const {
  if (!e_.enabled) return {};
  return {{"engagements", engagements_}, {"releases", releases_}, {"clutches", clutches_}};
}

std::vector<std::string> OperatorLaw::record_columns() const {
  std::vector<std::string> c;
  for (int j = 0; j < dof_; ++j) {
    const std::string k = dof_ > 1 ? std::to_string(j + 1) : "";
    c.push_back("x_op" + k);
    c.push_back("F_m" + k);
    c.push_back("F_r" + k);
    c.push_back("F_render" + k);
  }
  if (e_.enabled) {
    c.push_back("engagement");  // coupling gain g
    c.push_back("clutch");      // 1 while the clutch holds the operator force
  }
  return c;
}

namespace {
// `g` moved toward `target` by at most `rate` (a linear ramp).
double ramp_toward(double g, double target, double rate) noexcept {
  if (g < target) return std::min(target, g + rate);
  return std::max(target, g - rate);
}
}  // namespace

void OperatorLaw::step(LawStep& io) noexcept {
  seam::Sample& out = io.out[0];
  out.n = static_cast<std::uint16_t>(dof_);
  out.n_extra = 0;
  const bool position = m_.from == OperatorForceMapping::From::Position;
  const auto& pos = io.device->position;
  if (e_.enabled) {
    // The ramps advance by the time since the last period (the first period: none).
    const double dt = last_t_s_ < 0 ? 0.0 : std::max(0.0, io.t_s - last_t_s_);
    last_t_s_ = io.t_s;
    const double rate = e_.ramp_s > 0 ? dt / e_.ramp_s : 1.0;
    const bool pressed = !e_.deadman || io.device->button;
    if (pressed && !pressed_) {
      ++engagements_;
      if (e_.align && position)
        for (int j = 0; j < dof_; ++j) x0_[static_cast<std::size_t>(j)] = pos[static_cast<std::size_t>(j)];
    } else if (!pressed && pressed_) {
      ++releases_;
    }
    pressed_ = pressed;
    const bool clutch = e_.clutch && pressed && io.device->clutch;
    if (clutch && !clutched_) {
      ++clutches_;
      F_held_ = F_live_;  // the remote side keeps seeing this force while the hand moves
    } else if (!clutch && clutched_) {
      // Re-index: the mapping continues from the held force wherever the hand now is.
      if (position) {
        for (int j = 0; j < dof_; ++j) {
          const auto J = static_cast<std::size_t>(j);
          x0_[J] = pos[J] - F_held_[J] / m_.k_op;  // k_op > 0 (the loader requires it)
        }
      } else {
        blend_ = 0.0;  // a sensor cannot be re-indexed: blend from the held force instead
      }
    }
    clutched_ = clutch;
    g_ = ramp_toward(g_, pressed ? 1.0 : 0.0, rate);
    g_render_ = ramp_toward(g_render_, clutch ? 0.0 : 1.0, rate);
    if (!clutch) blend_ = ramp_toward(blend_, 1.0, rate);
  }
  std::size_t c = 0;
  for (int j = 0; j < dof_; ++j) {
    const auto J = static_cast<std::size_t>(j);
    const double x = pos[J];
    const double F_map = position ? m_.k_op * (x - x0_[J]) : io.device->force[J];
    const double F_live = clutched_ ? F_held_[J] : (1.0 - blend_) * F_held_[J] + blend_ * F_map;
    F_live_[J] = F_live;
    const double F_m = g_ * F_live;
    const double F_r = io.in[0].value(j);
    // The reflected force opposes the operator's push.
    const double render = -m_.render_gain * F_r * g_ * g_render_;
    io.command[J] = render;
    out.v[J] = F_m;
    io.record[c++] = x;
    io.record[c++] = F_m;
    io.record[c++] = F_r;
    io.record[c++] = render;
  }
  if (e_.enabled) {
    io.record[c++] = g_;
    io.record[c++] = clutched_ ? 1.0 : 0.0;
  }
}

}  // namespace csc::control

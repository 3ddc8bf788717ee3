// csc-teleop — the seam between the runtime and an architecture's control law.
//
// The runtime owns the device, the transport and the delay lines; once per period it hands
// the law the device state and the current (delayed) value of every input stream, and takes
// back a device command, the values to publish and the signals to record. A law is
// architecture code: one per role (master, slave, operator) and architecture. `step` is the
// real-time path: noexcept, no allocation, no locks, no logging. What crosses the seam are
// the plain values of seam/ (DeviceState, Sample), which control shares with device/ and
// transport/ without depending on either.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <cstdint>
#include <string>
#include <vector>

#include "seam/device_state.hpp"
#include "seam/sample.hpp"

namespace csc::config {
class Section;
}

namespace csc::control {

/// Most inputs or outputs a node has: a k × l multilateral slave has 2k inputs, so k ≤ 8 and
/// l ≤ 15. The cost is memory, not time (a tick touches only the ports a node has): LawStep
/// holds one Sample per possible output, ~5.5 kB per node at 16 (2.8 kB at 8).
inline constexpr int kMaxPorts = 16;
/// Most signals a law records.
inline constexpr int kMaxLawColumns = 48;

/// Current value of one input stream as the law sees it.
struct LawInput {
  const seam::Sample* sample = nullptr;  ///< newest visible sample, nullptr before the first
  /// Value `i`, or 0 before the first sample (zero history before t = 0, as the design assumes).
  double value(int i) const noexcept { return sample ? sample->v[i] : 0.0; }
};

/// One period's exchange between runtime and law.
struct LawStep {
  double t_s = 0.0;                            ///< trial time, s
  const seam::DeviceState* device = nullptr; ///< state read this period
  std::array<LawInput, kMaxPorts> in{};        ///< inputs, in the role's port order
  std::array<double, seam::kMaxJoints> command{};  ///< out: device command per joint
  std::array<seam::Sample, kMaxPorts> out{};    ///< out: n, n_extra and v of each output
  std::array<double, kMaxLawColumns> record{};       ///< out: the law's recorded signals
};

/// One named count a law reports in the node's summary (e.g. engagements).
struct LawCounter {
  std::string name;
  std::uint64_t value = 0;
};

/// An architecture's law for one role.
class NodeLaw {
 public:
  virtual ~NodeLaw() = default;
  /// Names of the recorded signals, in the order `step` fills `record` (with units, e.g.
  /// "x_m1_rad"). At most kMaxLawColumns.
  virtual std::vector<std::string> record_columns() const = 0;
  /// Computes one period. Real-time: noexcept, no allocation, locks, logging or I/O.
  virtual void step(LawStep& io) noexcept = 0;
  /// Refuses a device the law cannot work with (e.g. a deadman requested on a device without
  /// a button) with a config::ConfigError on `node` (the node's section). Called at load.
  virtual void check_device(const seam::DeviceInfo& /*info*/, const config::Section& /*node*/) const {}
  /// Events the law counted (for the node's summary); read after the loop stopped.
  virtual std::vector<LawCounter> counters() const { return {}; }
};

/// Sets output `o` of a period to the values `v`: the primary ones, then `n_extra` extra
/// (full-state) ones.
inline void put_output(LawStep& io, std::size_t o, std::initializer_list<double> v, int n_extra = 0) noexcept {
  seam::Sample& s = io.out[o];
  s.n = static_cast<std::uint16_t>(static_cast<int>(v.size()) - n_extra);
  s.n_extra = static_cast<std::uint16_t>(n_extra);
  std::size_t i = 0;
  for (double x : v) s.v[i++] = x;
}

/// Sets output `o` of a period to the `n` primary values at `v` (no extra values).
inline void put_output(LawStep& io, std::size_t o, const double* v, int n) noexcept {
  seam::Sample& s = io.out[o];
  s.n = static_cast<std::uint16_t>(n);
  s.n_extra = 0;
  for (int i = 0; i < n; ++i) s.v[i] = v[i];
}

/// Records `v` as the period's first recorded signals (in record_columns() order).
inline void put_record(LawStep& io, std::initializer_list<double> v) noexcept {
  std::size_t i = 0;
  for (double x : v) io.record[i++] = x;
}

/// A node law that holds one law object (its gains and model): the node classes of the
/// architectures derive from it, or are declared by CSC_NODE_LAW when that is all they hold.
template <class Law>
class LawNode : public NodeLaw {
 public:
  explicit LawNode(const Law& law) : law_(law) {}
  /// The law's gains and model.
  const Law& law() const noexcept { return law_; }

 protected:
  Law law_;
};

}  // namespace csc::control

/// Declares node law `CLASS`, a LawNode<LAW>; control/architectures/<name>.cpp defines its
/// record_columns() and step() (the real-time path).
#define CSC_NODE_LAW(CLASS, LAW)                             \
  class CLASS final : public ::csc::control::LawNode<LAW> { \
   public:                                                   \
    using LawNode::LawNode;                                  \
    CSC_NODE_LAW_INTERFACE;                                  \
  }

/// Declares, in a node law class, the two overrides its .cpp defines: record_columns() and
/// step() (the real-time path).
#define CSC_NODE_LAW_INTERFACE                                 \
  std::vector<std::string> record_columns() const override;  \
  void step(::csc::control::LawStep& io) noexcept override

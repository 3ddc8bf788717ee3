#include "runtime/node_lifecycle.hpp"

#include "runtime/node_process.hpp"

namespace csc::runtime {

bool NodeLifecycle::move(State a, State b, State to) noexcept {
  State s = state_.load(std::memory_order_acquire);
  while (s == a || s == b)
    if (state_.compare_exchange_weak(s, to, std::memory_order_acq_rel)) return true;
  return false;
}

void NodeLifecycle::finished(int exit_code) noexcept {
  state_.store(exit_code == kExitOk || exit_code == kExitInterrupted ? State::Done : State::Failed,
               std::memory_order_release);
}

const char* NodeLifecycle::name(State s) noexcept {
  switch (s) {
    case State::Starting: return "starting";
    case State::Waiting: return "waiting";
    case State::Ready: return "ready";
    case State::Running: return "running";
    case State::SafeStop: return "safe-stop";
    case State::Done: return "done";
    case State::Failed: return "failed";
  }
  return "?";
}

}  // namespace csc::runtime

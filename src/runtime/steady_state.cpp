#include "runtime/steady_state.hpp"

#include <algorithm>
#include <stdexcept>

namespace csc::runtime {

int NodeFinals::find(const std::string& name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

std::vector<std::string> headline_columns(const std::vector<std::string>& columns) {
  auto has = [&](const std::string& c) { return std::find(columns.begin(), columns.end(), c) != columns.end(); };
  std::vector<std::string> out;
  for (const char* h : kHeadlineSignals) {
    if (has(h)) out.push_back(h);
    for (int j = 1; has(std::string(h) + "_j" + std::to_string(j)); ++j) out.push_back(std::string(h) + "_j" + std::to_string(j));
  }
  return out;
}

NodeFinals node_finals(const Recording& r, double window_s) {
  NodeFinals f;
  f.names = headline_columns(r.columns);
  for (const auto& n : f.names) f.means.push_back(r.final_mean(n, window_s));
  return f;
}

FinalsWindow::FinalsWindow(const std::vector<std::string>& columns, double window_s, std::size_t max_rows)
    : names_(headline_columns(columns)), window_s_(window_s), capacity_(std::max<std::size_t>(max_rows, 1)) {
  const auto t = std::find(columns.begin(), columns.end(), "t_s");
  if (t == columns.end()) throw std::invalid_argument("FinalsWindow: the rows have no t_s column");
  t_index_ = static_cast<std::size_t>(t - columns.begin());
  for (const auto& n : names_)
    index_.push_back(static_cast<std::size_t>(std::find(columns.begin(), columns.end(), n) - columns.begin()));
  ring_.assign(capacity_ * (names_.size() + 1), 0.0);
}

void FinalsWindow::add(const double* row) noexcept {
  double* slot = &ring_[(rows_ % capacity_) * (names_.size() + 1)];
  slot[0] = row[t_index_];
  for (std::size_t k = 0; k < index_.size(); ++k) slot[k + 1] = row[index_[k]];
  ++rows_;
}

NodeFinals FinalsWindow::finals() const {
  NodeFinals f;
  f.names = names_;
  const std::size_t kept = std::min(rows_, capacity_), first = rows_ - kept, stride = names_.size() + 1;
  auto at = [&](std::size_t i, std::size_t k) { return ring_[((first + i) % capacity_) * stride + k]; };
  // Rows were forgotten while the oldest kept one is still inside the window: the ring was too
  // small and the means would not be those of the recording.
  if (first > 0 && at(0, 0) >= at(kept - 1, 0) - window_s_)
    throw std::logic_error("FinalsWindow: " + std::to_string(capacity_) + " rows do not cover the window");
  for (std::size_t k = 0; k < names_.size(); ++k)
    f.means.push_back(window_mean(kept, [&](std::size_t i) { return at(i, 0); }, [&](std::size_t i) { return at(i, k + 1); }, window_s_));
  return f;
}

}  // namespace csc::runtime

#include "runtime/recorder.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace csc::runtime {

namespace {
// A row's text reaches the file in writes of about this much (a killed node loses at most this).
constexpr std::size_t kWriteBytes = 1 << 16;
// Columns whose value changed in a row, remembered for the same-row lookup (bounds its cost).
constexpr std::size_t kSameRowLookup = 16;
}  // namespace

CsvRowFormatter::CsvRowFormatter(std::size_t columns) : cells_(columns), bits_(columns) {}

char* CsvRowFormatter::format(const double* row, char* out) noexcept {
  const std::size_t n = cells_.size();
  std::size_t changed[kSameRowLookup];
  std::size_t n_changed = 0;
  for (std::size_t c = 0; c < n; ++c) {
    const auto b = std::bit_cast<std::uint64_t>(row[c]);
    Cell& cell = cells_[c];
    if (!cell.valid || cell.bits != b) {
      // Same bits, same text: a column changed earlier in this row may hold this value.
      const Cell* same = nullptr;
      for (std::size_t i = 0; i < n_changed && !same; ++i)
        if (bits_[changed[i]] == b) same = &cells_[changed[i]];
      if (same) {
        std::memcpy(cell.text, same->text, same->len);
        cell.len = same->len;
      } else {
        cell.len = static_cast<std::uint8_t>(write_shortest(row[c], cell.text) - cell.text);
      }
      cell.bits = b;
      cell.valid = true;
      if (n_changed < kSameRowLookup) changed[n_changed++] = c;
    }
    bits_[c] = b;
    std::memcpy(out, cell.text, cell.len);
    out += cell.len;
    *out++ = ',';
  }
  if (n > 0) --out;  // the last separator becomes the end of the line
  *out++ = '\n';
  return out;
}

Recorder::Recorder(const std::string& path, std::vector<std::string> columns, std::size_t ring_rows)
    : path_(path), columns_(std::move(columns)), stride_(std::max<std::size_t>(columns_.size(), 1)), formatter_(columns_.size()) {
  if (columns_.size() > kMaxColumns)
    throw std::runtime_error("recorder: " + std::to_string(columns_.size()) + " columns, at most " +
                             std::to_string(kMaxColumns));
  std::size_t rows = 2;
  while (rows < ring_rows) rows <<= 1;
  mask_ = rows - 1;
  slots_ = std::make_unique_for_overwrite<double[]>(rows * stride_);  // written before read
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) throw std::runtime_error("cannot create recording " + path + ": " + std::strerror(errno));
  out_.resize(kWriteBytes + formatter_.max_row_chars() + 1);
  std::string header;
  for (std::size_t i = 0; i < columns_.size(); ++i) header += (i ? "," : "") + columns_[i];
  header += '\n';
  write_out(header.data(), header.size());
  writer_ = std::thread([this] { run(); });
}

Recorder::~Recorder() {
  try {
    close();
  } catch (...) {
  }
}

bool Recorder::try_push(const double* row) noexcept {
  const std::size_t head = head_.load(std::memory_order_relaxed);
  if (head - tail_cache_ > mask_) {
    tail_cache_ = tail_.load(std::memory_order_acquire);
    if (head - tail_cache_ > mask_) return false;
  }
  std::copy_n(row, columns_.size(), &slots_[(head & mask_) * stride_]);
  head_.store(head + 1, std::memory_order_release);
  return true;
}

bool Recorder::push(const double* row) noexcept {
  if (try_push(row)) return true;
  dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void Recorder::wake_writer() noexcept {
  if (!writer_woken_.load(std::memory_order_relaxed) && !writer_woken_.exchange(true, std::memory_order_acq_rel))
    data_ready_.release();
}

void Recorder::push_wait(const double* row) {
  while (!try_push(row)) {
    producer_waiting_.store(true, std::memory_order_seq_cst);
    wake_writer();
    if (try_push(row)) break;
    (void)space_.try_acquire_for(std::chrono::milliseconds(5));  // timed: a missed release only delays
  }
  // A quarter of the ring queued: wake the writer now rather than at its next poll. Checked
  // every few rows only: reading tail_ costs a cache miss while the writer moves it.
  const std::size_t head = head_.load(std::memory_order_relaxed);
  if (head < next_check_) return;
  const std::size_t quarter = (mask_ + 1) / 4;
  tail_cache_ = tail_.load(std::memory_order_acquire);
  if (head - tail_cache_ >= quarter) wake_writer();
  next_check_ = head + quarter / 8 + 1;
}

void Recorder::write_out(const char* data, std::size_t size) noexcept {
  while (size > 0 && !write_failed_) {
    const ssize_t w = ::write(fd_, data, size);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      write_failed_ = true;
      write_errno_ = w < 0 ? errno : EIO;
      return;
    }
    data += w;
    size -= static_cast<std::size_t>(w);
  }
}

bool Recorder::drain() {
  std::size_t tail = tail_.load(std::memory_order_relaxed);
  std::size_t head = head_.load(std::memory_order_acquire);
  if (tail == head) return false;
  std::size_t used = 0;
  const std::size_t start = tail;
  while (tail != head) {
    used = static_cast<std::size_t>(formatter_.format(&slots_[(tail & mask_) * stride_], out_.data() + used) - out_.data());
    ++tail;
    if (used >= kWriteBytes) {
      write_out(out_.data(), used);
      used = 0;
      // Room for the producer as soon as possible (it may be waiting in push_wait).
      tail_.store(tail, std::memory_order_release);
      if (producer_waiting_.load(std::memory_order_seq_cst) && producer_waiting_.exchange(false)) space_.release();
    }
    if (tail == head) head = head_.load(std::memory_order_acquire);
  }
  write_out(out_.data(), used);
  tail_.store(tail, std::memory_order_release);
  if (producer_waiting_.load(std::memory_order_seq_cst) && producer_waiting_.exchange(false)) space_.release();
  written_.fetch_add(tail - start, std::memory_order_relaxed);
  return true;
}

void Recorder::run() {
  while (true) {
    writer_woken_.store(false, std::memory_order_release);
    const bool stopping = stop_.load(std::memory_order_acquire);
    const bool any = drain();
    if (stopping) break;  // drained after the stop was seen: nothing can follow
    if (!any) (void)data_ready_.try_acquire_for(std::chrono::milliseconds(20));
  }
}

void Recorder::close() {
  if (closed_) return;
  closed_ = true;
  stop_.store(true, std::memory_order_release);
  data_ready_.release();
  if (writer_.joinable()) writer_.join();
  if (fd_ >= 0) {
    if (::close(fd_) != 0 && !write_failed_) {
      write_failed_ = true;
      write_errno_ = errno;
    }
    fd_ = -1;
  }
  if (write_failed_) throw std::runtime_error("write error on recording " + path_ + ": " + std::strerror(write_errno_));
}

}  // namespace csc::runtime

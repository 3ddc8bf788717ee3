// csc-teleop — CSV recording of a node's signals, written off the control loop.
//
// The loop pushes rows (one double per column, no wider) into a lock-free ring; a writer
// thread formats them and writes the file. Values are written in their shortest round-trip
// form (write_shortest), so a recording read back equals the values in memory bit for bit; a
// value whose bits equal the same column's in the previous row, or an earlier column's in the
// same row, reuses that text. A full ring drops rows (counted, reported) rather than blocking
// the real-time loop; csc-sim's push_wait waits for room instead and wakes the writer early.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <semaphore>
#include <string>
#include <thread>
#include <vector>

#include "runtime/shortest_text.hpp"

namespace csc::runtime {

/// Formats rows of a fixed number of columns as CSV lines. Keeps the text of the previous row:
/// a value with unchanged bits is copied, not formatted again (most recorded signals are
/// constant or repeated in a row: gains, delays, a command also recorded by the law).
class CsvRowFormatter {
 public:
  explicit CsvRowFormatter(std::size_t columns);
  /// Room a row needs in `out`.
  std::size_t max_row_chars() const noexcept { return cells_.size() * (kMaxDoubleChars + 1); }
  /// Writes one line ("v1,v2,…\n") of `row` (columns values) to `out`; returns the end.
  char* format(const double* row, char* out) noexcept;

 private:
  struct Cell {
    std::uint64_t bits = 0;
    bool valid = false;
    std::uint8_t len = 0;
    char text[kMaxDoubleChars];
  };
  std::vector<Cell> cells_;
  std::vector<std::uint64_t> bits_;  // this row's values, for the same-row lookup
};

class Recorder {
 public:
  static constexpr std::size_t kMaxColumns = 96;

  /// Opens `path` for writing and writes the header. Throws std::runtime_error when the file
  /// cannot be created or there are too many columns.
  Recorder(const std::string& path, std::vector<std::string> columns, std::size_t ring_rows = 8192);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Queues one row of `columns().size()` values. Real-time safe: never blocks, never calls
  /// the kernel; false (and counted) when the ring is full.
  bool push(const double* row) noexcept;
  /// Queues one row, waiting for room when the ring is full. NOT real-time: for csc-sim,
  /// which runs faster than the writer and must not lose rows.
  void push_wait(const double* row);
  /// Drains everything, flushes and closes the file (idempotent). Throws on a write error.
  void close();

  const std::vector<std::string>& columns() const noexcept { return columns_; }
  const std::string& path() const noexcept { return path_; }
  std::uint64_t rows_written() const noexcept { return written_.load(); }
  std::uint64_t rows_dropped() const noexcept { return dropped_.load(); }

 private:
  bool try_push(const double* row) noexcept;
  /// Formats and writes every queued row; true if there were any.
  bool drain();
  void run();
  void write_out(const char* data, std::size_t size) noexcept;
  void wake_writer() noexcept;

  std::string path_;
  std::vector<std::string> columns_;
  std::size_t stride_;  // doubles per row
  int fd_ = -1;
  bool write_failed_ = false;  // writer thread only, read after join
  int write_errno_ = 0;
  // The ring: rows_ slots of stride_ doubles; head_ (producer) and tail_ (writer) count rows.
  std::unique_ptr<double[]> slots_;
  std::size_t mask_ = 0;
  alignas(64) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_ = 0;  // producer's view of tail_
  std::size_t next_check_ = 0;  // push_wait looks at the writer's progress from this row on
  alignas(64) std::atomic<std::size_t> tail_{0};
  alignas(64) std::atomic<bool> writer_woken_{false};   // a wake-up is pending (push_wait)
  std::atomic<bool> producer_waiting_{false};             // push_wait found the ring full
  std::counting_semaphore<1 << 20> data_ready_{0}, space_{0};
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> written_{0}, dropped_{0};
  CsvRowFormatter formatter_;
  std::vector<char> out_;  // writer thread's text buffer
  std::thread writer_;
  bool closed_ = false;
};

}  // namespace csc::runtime

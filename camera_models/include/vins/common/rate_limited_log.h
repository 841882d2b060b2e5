#pragma once
/// @file
/// @brief A counter that says when one more log line is due: the first occurrence, then at most
/// once per period of *data* time (the stamps of the stream, not the wall clock, so a replay at
/// any speed logs the same lines). The input guards keep one per kind of bad input.

#include <cstdint>
#include <limits>

namespace vins {

class RateLimitedCounter {
 public:
  /// @brief At most one line per @p period_ns of data time (<= 0: every occurrence).
  explicit RateLimitedCounter(std::int64_t period_ns = 5'000'000'000) : period_ns_(period_ns) {}

  /// @brief Counts one occurrence at data time @p t_ns; true when a line is due. A stamp more
  /// than a period before the last line (the data clock went back) makes a line due too, so a
  /// clock reset does not silence the messages.
  bool tick(std::int64_t t_ns) {
    ++count_;
    ++since_line_;
    const bool due = last_line_ns_ == kNever || period_ns_ <= 0 ||
                     t_ns - last_line_ns_ >= period_ns_ || last_line_ns_ - t_ns > period_ns_;
    if (due) {
      last_line_ns_ = t_ns;
      lines_ += 1;
      since_line_ = 0;
    }
    return due;
  }

  /// @brief The next occurrence gets a line whatever its stamp (after the stream's clock was
  /// reset: a looping bag reaches the same stamps again, and the first line of each kind must not
  /// be swallowed as a repeat of the last loop's). Counts are kept.
  void rearm() { last_line_ns_ = kNever; }

  /// @brief Occurrences so far.
  std::int64_t count() const { return count_; }
  /// @brief Occurrences not reported by a line (since the last line).
  std::int64_t sinceLastLine() const { return since_line_; }
  /// @brief Lines that were due so far.
  std::int64_t lines() const { return lines_; }

 private:
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();
  std::int64_t period_ns_;
  std::int64_t last_line_ns_ = kNever;
  std::int64_t count_ = 0;
  std::int64_t since_line_ = 0;
  std::int64_t lines_ = 0;
};

}  // namespace vins

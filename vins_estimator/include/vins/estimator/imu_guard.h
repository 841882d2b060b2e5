#pragma once
/// @file
/// @brief The IMU stream guard: every raw sample passes here before the synchronizer, so bad
/// input is dropped and counted instead of reaching the preintegration (a NaN there poisons the
/// whole window; a duplicate stamp is a zero dt; an absurd value is a jump of the state).
///
/// Per sample, in this order (the first that applies decides):
///  1. a NaN or infinite value: dropped (kNonFinite);
///  2. a component beyond the limits (ImuGuardOptions::max_acc_mps2, max_gyr_radps): dropped
///     (kOutOfRange): saturated or garbage;
///  3. a stamp equal to the previous accepted one: dropped (kDuplicate);
///  4. a stamp before it: dropped (kOutOfOrder), unless clock_reset_samples such samples in a row
///     form a stream of their own (increasing, without a long gap): then the clock went back for
///     good (a bag played again, a time-sync step) and the sample is accepted with kRestart;
///  5. a gap over max_bridged_gap_s since the previous accepted sample: the sample is held back
///     (kHeldAfterGap, dropped). If the next one continues from it, the gap is real: that one is
///     accepted with kRestart (the caller re-initializes; the held sample is not needed). If the
///     next one instead continues the old stream, the held stamp was a glitch (a far-future
///     stamp): it is counted as a stamp jump and the stream goes on as if nothing happened;
///  6. a gap over report_gap_s (and up to max_bridged_gap_s): accepted (kAcceptedAfterGap); the
///     synchronizer bridges it by linear interpolation, and it is counted;
///  7. otherwise kAccepted.
///
/// kRestart means: process what can be processed with the IMU received so far, then reset the
/// estimator and the synchronizer (MeasurementSynchronizer::restart()), then add this sample.
///
/// Messages: one line per kind when due (the first occurrence, then at most once per
/// log_period_s of data time, with the count), see check(); every restart gets its line.

#include <cstdint>
#include <optional>
#include <string>

#include "vins/common/rate_limited_log.h"
#include "vins/estimator/imu_types.h"

namespace vins::estimator {

/// @brief What the guard decided about one sample (see the file comment).
enum class ImuVerdict {
  kAccepted,
  kAcceptedAfterGap,  ///< accepted; a gap in (report_gap_s, max_bridged_gap_s] was bridged
  kRestart,           ///< accepted, but re-initialize first (long gap or clock reset)
  kNonFinite,         ///< dropped: NaN or inf
  kOutOfRange,        ///< dropped: beyond max_acc_mps2 / max_gyr_radps
  kDuplicate,         ///< dropped: stamp equal to the previous accepted one
  kOutOfOrder,        ///< dropped: stamp before the previous accepted one
  kHeldAfterGap,      ///< dropped: first sample after a long gap, the next one decides
};

/// @brief A short name ("accepted", "non_finite", ...).
const char* imuVerdictName(ImuVerdict verdict);

/// @brief True for the verdicts whose sample goes on to the synchronizer.
inline bool isAccepted(ImuVerdict v) {
  return v == ImuVerdict::kAccepted || v == ImuVerdict::kAcceptedAfterGap ||
         v == ImuVerdict::kRestart;
}

/// @brief Limits of the guard. The defaults fit a flight-controller IMU at 100-1000 Hz.
struct ImuGuardOptions {
  /// Per axis [m/s^2]: 16 g, the largest common accelerometer range (EuRoC's ADIS16448: 18 g
  /// but never above 3 g in flight). A reading beyond it is garbage or a clipped crash.
  double max_acc_mps2 = 16.0 * 9.80665;
  /// Per axis [rad/s]: 35, just above 2000 deg/s (34.9 rad/s), the largest common gyro range.
  double max_gyr_radps = 35.0;
  /// Gaps up to this are bridged by interpolation [s]; longer ones re-initialize. Measured with
  /// vins_run on generated 8-10 s sequences, a gap bridged at three places each: 0.25 s adds at
  /// most 0.012 m to the ATE on `short` and `fast` (baselines 0.021 and 0.009 m); 0.5 s adds up
  /// to 0.16 m on `fast` (2.25 m/s): the one interpolated step misses too much of the motion.
  double max_bridged_gap_s = 0.25;
  /// Gaps over this (and up to max_bridged_gap_s) are counted and logged as bridged [s].
  double report_gap_s = 0.025;
  /// Samples in a row before the guard believes a clock that went back (0: never).
  int clock_reset_samples = 20;
  /// At most one line per kind per this much data time [s].
  double log_period_s = 5.0;

  /// @brief Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// @brief The guard's counters (accepted samples and every kind of drop or event).
struct ImuGuardCounts {
  std::int64_t accepted = 0;
  std::int64_t non_finite = 0;
  std::int64_t out_of_range = 0;
  std::int64_t duplicate = 0;
  std::int64_t out_of_order = 0;
  std::int64_t held_after_gap = 0;  ///< first samples after long gaps (dropped)
  std::int64_t stamp_jumps = 0;     ///< held samples that turned out to be far-future glitches
  std::int64_t gaps_bridged = 0;
  std::int64_t gap_resets = 0;    ///< long gaps: kRestart
  std::int64_t clock_resets = 0;  ///< the clock went back for good: kRestart
  double longest_bridged_gap_s = 0.0;

  /// @brief Every sample that did not go on.
  std::int64_t dropped() const {
    return non_finite + out_of_range + duplicate + out_of_order + held_after_gap;
  }
};

class ImuGuard {
 public:
  /// @brief Throws std::invalid_argument on invalid @p options.
  explicit ImuGuard(const ImuGuardOptions& options = {});

  /// @brief Decides about @p sample. When @p message is given it is set to one line describing
  /// the event when a line is due for its kind (cleared otherwise; never for kAccepted).
  ImuVerdict check(const ImuSample& sample, std::string* message = nullptr);

  const ImuGuardCounts& counts() const { return counts_; }
  const ImuGuardOptions& options() const { return options_; }
  /// @brief The stamp of the last accepted sample.
  std::optional<std::int64_t> lastAcceptedNs() const { return last_ns_; }

 private:
  ImuVerdict checkStamp(const ImuSample& sample, std::string* message);
  ImuVerdict accept(const ImuSample& sample, ImuVerdict verdict);

  ImuGuardOptions options_;
  std::int64_t max_gap_ns_;
  std::int64_t report_gap_ns_;
  ImuGuardCounts counts_;
  std::optional<std::int64_t> last_ns_;
  std::optional<std::int64_t> held_ns_;  ///< the sample held after a long gap
  int back_run_ = 0;                     ///< samples in a row before last_ns_
  std::int64_t back_run_last_ns_ = 0;
  RateLimitedCounter log_non_finite_, log_out_of_range_, log_duplicate_, log_out_of_order_,
      log_gap_bridged_, log_stamp_jump_;
};

}  // namespace vins::estimator

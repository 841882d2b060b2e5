#include "vins/estimator/imu_guard.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace vins::estimator {

namespace {

int64_t secondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

std::string stampText(int64_t t_ns) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.6f s", 1e-9 * static_cast<double>(t_ns));
  return buf;
}

/// Sets @p message to "IMU: <text> (<count> so far)" when @p counter says a line is due.
void report(RateLimitedCounter* counter, int64_t t_ns, const std::string& text,
            std::string* message) {
  if (!counter->tick(t_ns) || message == nullptr) return;
  *message = "IMU: " + text + " (" + std::to_string(counter->count()) + " so far)";
}

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

/// Restarts are rare and matter: every one gets its line.
void restartMessage(const std::string& text, std::string* message) {
  if (message != nullptr) *message = "IMU: " + text;
}

}  // namespace

const char* imuVerdictName(ImuVerdict verdict) {
  switch (verdict) {
    case ImuVerdict::kAccepted:
      return "accepted";
    case ImuVerdict::kAcceptedAfterGap:
      return "accepted_after_gap";
    case ImuVerdict::kRestart:
      return "restart";
    case ImuVerdict::kNonFinite:
      return "non_finite";
    case ImuVerdict::kOutOfRange:
      return "out_of_range";
    case ImuVerdict::kDuplicate:
      return "duplicate";
    case ImuVerdict::kOutOfOrder:
      return "out_of_order";
    case ImuVerdict::kHeldAfterGap:
      return "held_after_gap";
  }
  return "unknown";
}

void ImuGuardOptions::validate() const {
  const auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("ImuGuardOptions: ") + what);
  };
  require(std::isfinite(max_acc_mps2) && max_acc_mps2 > 0.0, "max_acc_mps2 must be > 0");
  require(std::isfinite(max_gyr_radps) && max_gyr_radps > 0.0, "max_gyr_radps must be > 0");
  require(std::isfinite(max_bridged_gap_s) && max_bridged_gap_s > 0.0,
          "max_bridged_gap_s must be > 0");
  require(std::isfinite(report_gap_s) && report_gap_s > 0.0 && report_gap_s <= max_bridged_gap_s,
          "report_gap_s must be in (0, max_bridged_gap_s]");
  require(clock_reset_samples == 0 || clock_reset_samples >= 2,
          "clock_reset_samples must be 0 (never) or >= 2");
  require(std::isfinite(log_period_s) && log_period_s >= 0.0, "log_period_s must be >= 0");
}

ImuGuard::ImuGuard(const ImuGuardOptions& options)
    : options_((options.validate(), options)),
      max_gap_ns_(secondsToNs(options.max_bridged_gap_s)),
      report_gap_ns_(secondsToNs(options.report_gap_s)),
      log_non_finite_(secondsToNs(options.log_period_s)),
      log_out_of_range_(secondsToNs(options.log_period_s)),
      log_duplicate_(secondsToNs(options.log_period_s)),
      log_out_of_order_(secondsToNs(options.log_period_s)),
      log_gap_bridged_(secondsToNs(options.log_period_s)),
      log_stamp_jump_(secondsToNs(options.log_period_s)) {}

ImuVerdict ImuGuard::check(const ImuSample& sample, std::string* message) {
  if (message != nullptr) message->clear();
  if (!finite(sample.acc_mps2) || !finite(sample.gyr_radps)) {
    ++counts_.non_finite;
    report(&log_non_finite_, sample.t_ns,
           "sample at " + stampText(sample.t_ns) + " dropped: NaN or inf value", message);
    return ImuVerdict::kNonFinite;
  }
  const double acc = sample.acc_mps2.cwiseAbs().maxCoeff();
  const double gyr = sample.gyr_radps.cwiseAbs().maxCoeff();
  if (acc > options_.max_acc_mps2 || gyr > options_.max_gyr_radps) {
    ++counts_.out_of_range;
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "dropped: |acc| %.4g m/s^2 (limit %.4g) or |gyr| %.4g rad/s (limit %.4g) "
                  "beyond the limits",
                  acc, options_.max_acc_mps2, gyr, options_.max_gyr_radps);
    report(&log_out_of_range_, sample.t_ns, "sample at " + stampText(sample.t_ns) + " " + buf,
           message);
    return ImuVerdict::kOutOfRange;
  }
  return checkStamp(sample, message);
}

ImuVerdict ImuGuard::checkStamp(const ImuSample& sample, std::string* message) {
  const int64_t t = sample.t_ns;
  if (!last_ns_) return accept(sample, ImuVerdict::kAccepted);

  if (held_ns_) {
    const int64_t held = *held_ns_;
    if (t > held && t - held <= max_gap_ns_) {  // the stream goes on after the gap: it is real
      const int64_t gap_ns = held - *last_ns_;
      held_ns_.reset();
      ++counts_.gap_resets;
      restartMessage("gap of " + std::to_string(1e-9 * static_cast<double>(gap_ns)) + " s (" +
                         stampText(*last_ns_) + " -> " + stampText(held) + ") over the limit of " +
                         std::to_string(options_.max_bridged_gap_s) + " s: re-initializing",
                     message);
      return accept(sample, ImuVerdict::kRestart);
    }
    if (t > *last_ns_ && t - *last_ns_ <= max_gap_ns_) {  // the old stream goes on: a glitch
      ++counts_.stamp_jumps;
      report(&log_stamp_jump_, *last_ns_,
             "sample stamped " + stampText(held) + " after " + stampText(*last_ns_) +
                 " was a stamp glitch, not a gap: dropped",
             message);
      held_ns_.reset();
      // Falls through: this sample is judged against the old stream.
    } else if (t > *last_ns_) {  // another far stamp: it replaces the held one
      held_ns_ = t;
      ++counts_.held_after_gap;
      return ImuVerdict::kHeldAfterGap;
    }
    // t <= last: judged below as a duplicate or out of order, the held sample stays.
  }

  if (t == *last_ns_) {
    ++counts_.duplicate;
    report(&log_duplicate_, *last_ns_, "sample dropped: duplicate stamp " + stampText(t), message);
    return ImuVerdict::kDuplicate;
  }
  if (t < *last_ns_) {
    if (back_run_ > 0 && t > back_run_last_ns_ && t - back_run_last_ns_ <= max_gap_ns_) {
      ++back_run_;
    } else {
      back_run_ = 1;
    }
    back_run_last_ns_ = t;
    if (options_.clock_reset_samples > 0 && back_run_ >= options_.clock_reset_samples) {
      ++counts_.clock_resets;
      const int64_t before = *last_ns_;
      held_ns_.reset();
      for (RateLimitedCounter* log : {&log_non_finite_, &log_out_of_range_, &log_duplicate_,
                                      &log_out_of_order_, &log_gap_bridged_, &log_stamp_jump_}) {
        log->rearm();
      }
      restartMessage("the clock went back from " + stampText(before) + " to " + stampText(t) +
                         " for " + std::to_string(back_run_) +
                         " samples in a row: accepting the new clock, re-initializing",
                     message);
      return accept(sample, ImuVerdict::kRestart);
    }
    ++counts_.out_of_order;
    report(
        &log_out_of_order_, *last_ns_,
        "sample dropped: stamp " + stampText(t) + " not after the previous " + stampText(*last_ns_),
        message);
    return ImuVerdict::kOutOfOrder;
  }

  const int64_t gap = t - *last_ns_;
  if (gap > max_gap_ns_) {
    held_ns_ = t;
    ++counts_.held_after_gap;
    return ImuVerdict::kHeldAfterGap;
  }
  if (gap > report_gap_ns_) {
    ++counts_.gaps_bridged;
    const double gap_s = 1e-9 * static_cast<double>(gap);
    counts_.longest_bridged_gap_s = std::max(counts_.longest_bridged_gap_s, gap_s);
    report(&log_gap_bridged_, t,
           "gap of " + std::to_string(gap_s) + " s before " + stampText(t) +
               " bridged by interpolation",
           message);
    return accept(sample, ImuVerdict::kAcceptedAfterGap);
  }
  return accept(sample, ImuVerdict::kAccepted);
}

ImuVerdict ImuGuard::accept(const ImuSample& sample, ImuVerdict verdict) {
  last_ns_ = sample.t_ns;
  back_run_ = 0;
  ++counts_.accepted;
  return verdict;
}

}  // namespace vins::estimator

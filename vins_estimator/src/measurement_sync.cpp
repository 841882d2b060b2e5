#include "vins/estimator/measurement_sync.h"

#include <cmath>

namespace vins::estimator {

ImuSample interpolateImu(const ImuSample& a, const ImuSample& b, int64_t t_ns) {
  if (b.t_ns <= a.t_ns) return b;
  const double w = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  ImuSample out;
  out.t_ns = t_ns;
  out.acc_mps2 = (1.0 - w) * a.acc_mps2 + w * b.acc_mps2;
  out.gyr_radps = (1.0 - w) * a.gyr_radps + w * b.gyr_radps;
  return out;
}

void MeasurementSynchronizer::addImu(const ImuSample& sample) {
  if (sample.t_ns <= last_imu_t_ns_) {
    ++stats_.imu_out_of_order;
    return;
  }
  last_imu_t_ns_ = sample.t_ns;
  imu_.push_back(sample);
}

void MeasurementSynchronizer::restart() {
  imu_.clear();
  frames_.clear();
  boundary_.reset();
  last_imu_t_ns_ = INT64_MIN;
}

void MeasurementSynchronizer::addFrame(const tracker::FeatureFrame& frame) {
  frames_.push_back(frame);
}

std::optional<SyncedMeasurement> MeasurementSynchronizer::next(double td_s) {
  while (!frames_.empty()) {
    const int64_t t_state = frames_.front().t_ns + static_cast<int64_t>(std::llround(td_s * 1e9));
    if (imu_.empty() && !boundary_) return std::nullopt;  // no IMU yet: wait
    const int64_t first_t = boundary_ ? boundary_->t_ns : imu_.front().t_ns;
    if (t_state < first_t) {  // older than the IMU we have: it can never be integrated
      frames_.pop_front();
      ++stats_.frames_before_imu;
      continue;
    }
    if (imu_.empty() || imu_.back().t_ns < t_state) return std::nullopt;  // IMU lags: wait
    SyncedMeasurement m;
    m.frame = std::move(frames_.front());
    frames_.pop_front();
    if (boundary_) m.imu.push_back(*boundary_);
    while (!imu_.empty() && imu_.front().t_ns < t_state) {
      m.imu.push_back(imu_.front());
      imu_.pop_front();
    }
    // imu_.front() is now at or after the state time: interpolate the boundary sample there.
    const ImuSample& after = imu_.front();
    const ImuSample boundary =
        after.t_ns == t_state || m.imu.empty() ? after : interpolateImu(m.imu.back(), after, t_state);
    if (after.t_ns == t_state) imu_.pop_front();
    m.imu.push_back(boundary);
    boundary_ = boundary;
    return m;
  }
  return std::nullopt;
}

}  // namespace vins::estimator

#include "vins/estimator/feature_manager.h"

#include <Eigen/SVD>
#include <cmath>

namespace vins::estimator {

FeatureManager::FeatureManager(const FeatureManagerParams& params) : params_(params) {}

void FeatureManager::clear() {
  tracks_.clear();
  by_id_.clear();
  last_tracked_ = 0;
}

void FeatureManager::erase(std::list<FeatureTrack>::iterator it) {
  by_id_.erase(it->id);
  tracks_.erase(it);
}

bool FeatureManager::addFrame(int frame_index, const tracker::FeatureFrame& frame, double td_s) {
  last_tracked_ = 0;
  for (const tracker::FeaturePoint& p : frame.points) {
    if (!tracker::isPublishable(p)) continue;
    FeatureObservation obs{p.xyz, p.uv_px, p.velocity_per_s, td_s};
    const auto found = by_id_.find(p.id);
    if (found == by_id_.end()) {
      FeatureTrack track;
      track.id = p.id;
      track.start_frame = frame_index;
      track.observations.push_back(obs);
      tracks_.push_back(std::move(track));
      by_id_[p.id] = std::prev(tracks_.end());
    } else if (found->second->endFrame() == frame_index - 1) {
      found->second->observations.push_back(obs);
      ++last_tracked_;
    }
    // A track with a gap (it left the window's frames and came back) is not extended: its
    // observations must stay consecutive. The tracker never produces one.
  }
  if (frame_index < 2 || last_tracked_ < params_.min_tracked_for_keyframe) return true;

  // Mean parallax between the second and third newest frames of the features seen in both
  // (VINS-Mono's compensatedParallax2 without rotation compensation).
  double parallax_sum = 0.0;
  int parallax_num = 0;
  for (const FeatureTrack& t : tracks_) {
    if (t.start_frame <= frame_index - 2 && t.endFrame() >= frame_index - 1) {
      const Eigen::Vector3d& a = t.observations[static_cast<std::size_t>(frame_index - 2 - t.start_frame)].xyz;
      const Eigen::Vector3d& b = t.observations[static_cast<std::size_t>(frame_index - 1 - t.start_frame)].xyz;
      parallax_sum += (a.head<2>() / a.z() - b.head<2>() / b.z()).norm();
      ++parallax_num;
    }
  }
  if (parallax_num == 0) return true;
  return parallax_sum / parallax_num >= params_.min_parallax;
}

std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> FeatureManager::correspondences(
    int a, int b) const {
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> out;
  for (const FeatureTrack& t : tracks_) {
    if (t.start_frame <= a && t.endFrame() >= b) {
      out.emplace_back(t.observations[static_cast<std::size_t>(a - t.start_frame)].xyz,
                       t.observations[static_cast<std::size_t>(b - t.start_frame)].xyz);
    }
  }
  return out;
}

bool FeatureManager::isUsable(const FeatureTrack& t) const {
  return t.observations.size() >= 2 && t.start_frame < params_.window_size - 2;
}

int FeatureManager::usableCount() const {
  int n = 0;
  for (const FeatureTrack& t : tracks_) n += isUsable(t) ? 1 : 0;
  return n;
}

void FeatureManager::triangulate(const std::vector<Eigen::Matrix3d>& R_w_b,
                                 const std::vector<Eigen::Vector3d>& p_w_b,
                                 const Eigen::Matrix3d& R_b_c, const Eigen::Vector3d& p_b_c) {
  for (FeatureTrack& t : tracks_) {
    if (!isUsable(t) || t.depth_m > 0.0) continue;
    // Each observation x_j (normalized) of X (in the start camera i) gives two rows of
    // A X_h = 0 with P_j = [R_cj_ci | t_cj_ci] (the VINS-Mono T-RO paper / the original's
    // triangulation).
    const std::size_t i = static_cast<std::size_t>(t.start_frame);
    const Eigen::Matrix3d R_w_ci = R_w_b[i] * R_b_c;
    const Eigen::Vector3d p_w_ci = R_w_b[i] * p_b_c + p_w_b[i];
    Eigen::MatrixXd A(2 * t.observations.size(), 4);
    for (std::size_t k = 0; k < t.observations.size(); ++k) {
      const std::size_t j = i + k;
      const Eigen::Matrix3d R_w_cj = R_w_b[j] * R_b_c;
      const Eigen::Vector3d p_w_cj = R_w_b[j] * p_b_c + p_w_b[j];
      Eigen::Matrix<double, 3, 4> P;
      P.leftCols<3>() = R_w_cj.transpose() * R_w_ci;
      P.col(3) = R_w_cj.transpose() * (p_w_ci - p_w_cj);
      const Eigen::Vector3d f = t.observations[k].xyz.normalized();
      A.row(static_cast<Eigen::Index>(2 * k)) = f[0] * P.row(2) - f[2] * P.row(0);
      A.row(static_cast<Eigen::Index>(2 * k + 1)) = f[1] * P.row(2) - f[2] * P.row(1);
    }
    const Eigen::Vector4d X = Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeThinV).matrixV().col(3);
    const double depth = X[2] / X[3];
    t.depth_m = (std::isfinite(depth) && depth >= params_.min_depth_m) ? depth : params_.init_depth_m;
  }
}

std::vector<double> FeatureManager::inverseDepths() const {
  std::vector<double> out;
  for (const FeatureTrack& t : tracks_) {
    if (isUsable(t)) out.push_back(1.0 / t.depth_m);
  }
  return out;
}

void FeatureManager::setInverseDepths(const std::vector<double>& inverse_depths) {
  std::size_t k = 0;
  for (FeatureTrack& t : tracks_) {
    if (!isUsable(t)) continue;
    const double inv = inverse_depths.at(k++);
    t.depth_m = 1.0 / inv;
    t.state = t.depth_m < 0.0 ? FeatureTrack::State::kFailed : FeatureTrack::State::kSolved;
  }
}

void FeatureManager::clearDepths() {
  for (FeatureTrack& t : tracks_) {
    t.depth_m = -1.0;
    t.state = FeatureTrack::State::kNotSolved;
  }
}

void FeatureManager::removeFailures() {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto next = std::next(it);
    if (it->state == FeatureTrack::State::kFailed) erase(it);
    it = next;
  }
}

void FeatureManager::removeIds(const std::vector<std::int64_t>& ids) {
  for (const std::int64_t id : ids) {
    const auto found = by_id_.find(id);
    if (found != by_id_.end()) erase(found->second);
  }
}

void FeatureManager::removeOldest() {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto next = std::next(it);
    if (it->start_frame != 0) {
      --it->start_frame;
    } else {
      it->observations.erase(it->observations.begin());
      if (it->observations.empty()) erase(it);
    }
    it = next;
  }
}

void FeatureManager::removeOldestShiftDepth(const Eigen::Matrix3d& R_w_c_old,
                                            const Eigen::Vector3d& p_w_c_old,
                                            const Eigen::Matrix3d& R_w_c_new,
                                            const Eigen::Vector3d& p_w_c_new) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto next = std::next(it);
    if (it->start_frame != 0) {
      --it->start_frame;
    } else {
      const Eigen::Vector3d x_old = it->observations.front().xyz;
      it->observations.erase(it->observations.begin());
      if (it->observations.size() < 2) {
        erase(it);
      } else if (it->depth_m > 0.0) {
        const Eigen::Vector3d X_w = R_w_c_old * (x_old / x_old.z() * it->depth_m) + p_w_c_old;
        const double z_new = (R_w_c_new.transpose() * (X_w - p_w_c_new)).z();
        it->depth_m = z_new > 0.0 ? z_new : params_.init_depth_m;
      }
    }
    it = next;
  }
}

void FeatureManager::removeSecondNewest(int newest) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    auto next = std::next(it);
    if (it->start_frame == newest) {
      --it->start_frame;
    } else if (it->endFrame() >= newest - 1) {
      const std::size_t j = static_cast<std::size_t>(newest - 1 - it->start_frame);
      it->observations.erase(it->observations.begin() + static_cast<std::ptrdiff_t>(j));
      if (it->observations.empty()) erase(it);
    }
    it = next;
  }
}

}  // namespace vins::estimator

#include "vins/render/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/core/utility.hpp>

namespace vins::render {

namespace {
constexpr float kMissGrey = 128.0f;
constexpr double kMinCosIncidence = 1e-3;
constexpr int kMaxRollingShutterIterations = 30;

Eigen::Vector3f liftOrZero(const camera_models::Camera& cam, double u, double v) {
  const std::optional<Eigen::Vector3d> ray = cam.tryLiftSphere(Eigen::Vector2d(u, v));
  if (!ray || !ray->allFinite() || ray->norm() < 1e-12) return Eigen::Vector3f::Zero();
  return ray->normalized().cast<float>();
}

double angleBetween(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  if (a.isZero() || b.isZero()) return 0.0;
  const Eigen::Vector3d ad = a.cast<double>(), bd = b.cast<double>();
  return std::atan2(ad.cross(bd).norm(), ad.dot(bd));
}
}  // namespace

Renderer::Renderer(std::shared_ptr<const Scene> scene, camera_models::CameraPtr camera,
                   const RendererOptions& options)
    : scene_(std::move(scene)), camera_(std::move(camera)), options_(options) {
  if (!scene_) throw std::invalid_argument("Renderer: null scene");
  if (!camera_) throw std::invalid_argument("Renderer: null camera");
  if (options_.supersampling < 1) throw std::invalid_argument("Renderer: supersampling < 1");
  width_ = camera_->imageWidth();
  height_ = camera_->imageHeight();
  const int n = options_.supersampling;
  const size_t n2 = static_cast<size_t>(n) * static_cast<size_t>(n);
  const size_t pixels = static_cast<size_t>(width_) * static_cast<size_t>(height_);
  sample_rays_c_.resize(pixels * n2);
  centre_rays_c_.resize(pixels);
  sample_angle_rad_.resize(pixels);
  // Lifting is independent per pixel, so a parallel cache build is deterministic.
  cv::parallel_for_(cv::Range(0, height_), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      for (int u = 0; u < width_; ++u) {
        const size_t pix = static_cast<size_t>(v) * static_cast<size_t>(width_) +
                           static_cast<size_t>(u);
        centre_rays_c_[pix] = liftOrZero(*camera_, u, v);
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            const double su = u + (i + 0.5) / n - 0.5;
            const double sv = v + (j + 0.5) / n - 0.5;
            sample_rays_c_[pix * n2 + static_cast<size_t>(j * n + i)] =
                liftOrZero(*camera_, su, sv);
          }
        }
      }
    }
  });
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      const size_t pix = static_cast<size_t>(v * width_ + u);
      const int un = u + 1 < width_ ? u + 1 : u - 1;
      const int vn = v + 1 < height_ ? v + 1 : v - 1;
      const Eigen::Vector3f& r = centre_rays_c_[pix];
      double ang = 0.0;
      if (un >= 0) {
        ang = std::max(ang, angleBetween(r, centre_rays_c_[static_cast<size_t>(v * width_ + un)]));
      }
      if (vn >= 0) {
        ang = std::max(ang, angleBetween(r, centre_rays_c_[static_cast<size_t>(vn * width_ + u)]));
      }
      sample_angle_rad_[pix] = static_cast<float>(ang / n);
    }
  }
}

double Renderer::rowTime(double t_frame_s, double readout_s, double row) const {
  return t_frame_s + readout_s * (row - 0.5 * height_) / height_;
}

cv::Mat Renderer::render(const Eigen::Isometry3d& T_w_c, const FrameOptions& frame,
                         cv::Mat* depth) const {
  const RowPose pose{T_w_c.linear(), T_w_c.translation()};
  return renderRows(std::vector<RowPose>(static_cast<size_t>(height_), pose), frame, depth);
}

cv::Mat Renderer::renderRollingShutter(const PoseFunction& T_w_c_at, double t_frame_s,
                                       double readout_s, const FrameOptions& frame,
                                       cv::Mat* depth) const {
  std::vector<RowPose> poses(static_cast<size_t>(height_));
  for (int r = 0; r < height_; ++r) {
    const Eigen::Isometry3d T = T_w_c_at(rowTime(t_frame_s, readout_s, r));
    poses[static_cast<size_t>(r)] = {T.linear(), T.translation()};
  }
  return renderRows(poses, frame, depth);
}

cv::Mat Renderer::renderRows(const std::vector<RowPose>& poses, const FrameOptions& frame,
                             cv::Mat* depth) const {
  cv::Mat image(height_, width_, CV_8UC1);
  if (depth) depth->create(height_, width_, CV_32FC1);
  auto body = [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      renderRow(r, poses[static_cast<size_t>(r)], frame, image.ptr<uint8_t>(r),
                depth ? depth->ptr<float>(r) : nullptr);
    }
  };
  if (options_.parallel) {
    cv::parallel_for_(cv::Range(0, height_), body);
  } else {
    body(cv::Range(0, height_));
  }
  return image;
}

void Renderer::renderRow(int row, const RowPose& pose, const FrameOptions& frame, uint8_t* out,
                         float* depth_row) const {
  const int n = options_.supersampling;
  const size_t n2 = static_cast<size_t>(n) * static_cast<size_t>(n);
  const float inv_n2 = 1.0f / static_cast<float>(n2);
  const Scene& scene = *scene_;
  const Eigen::Matrix3d& R = pose.R_w_c;
  const Eigen::Vector3d& o = pose.p_w_c;
  // Noise from a generator seeded per (frame seed, row): independent of any row split.
  SplitMix64 noise(frame.noise_seed * 0x9E3779B97F4A7C15ULL ^
                   (static_cast<uint64_t>(row) + 0x632BE59BD9B4E019ULL));
  RayHit hit;
  for (int u = 0; u < width_; ++u) {
    const size_t pix = static_cast<size_t>(row) * static_cast<size_t>(width_) +
                       static_cast<size_t>(u);
    const double ang = sample_angle_rad_[pix];
    const Eigen::Vector3f* rays = &sample_rays_c_[pix * n2];
    float sum = 0.0f;
    for (size_t k = 0; k < n2; ++k) {
      if (rays[k].isZero()) continue;
      const Eigen::Vector3d d = (R * rays[k].cast<double>()).normalized();
      if (!scene.castRay(o, d, &hit)) {
        sum += kMissGrey;
        continue;
      }
      const double footprint =
          options_.use_mipmaps
              ? hit.range_m * ang / std::sqrt(std::max(hit.cos_incidence, kMinCosIncidence))
              : 0.0;
      sum += scene.shade(hit, footprint);
    }
    double value = frame.gain * static_cast<double>(sum * inv_n2);
    if (frame.noise_sigma > 0.0) value += frame.noise_sigma * noise.gaussian();
    out[u] = static_cast<uint8_t>(std::clamp(value, 0.0, 255.0) + 0.5);  // round half up
    if (depth_row) {
      const Eigen::Vector3f& rc = centre_rays_c_[pix];
      float z = std::numeric_limits<float>::quiet_NaN();
      if (!rc.isZero()) {
        const Eigen::Vector3d rcd = rc.cast<double>().normalized();
        if (scene.castRay(o, (R * rcd).normalized(), &hit)) {
          z = static_cast<float>(frame.depth_kind == DepthKind::kZ ? hit.range_m * rcd.z()
                                                                   : hit.range_m);
        }
      }
      depth_row[u] = z;
    }
  }
}

PointProjection Renderer::classify(const Eigen::Isometry3d& T_w_c, const Eigen::Vector3d& X_w,
                                   Eigen::Vector2d* px, bool* projectable) const {
  PointProjection result;
  const Eigen::Vector3d P_c = T_w_c.inverse() * X_w;
  *projectable = camera_->isProjectable(P_c);
  if (!*projectable) return result;
  *px = camera_->spaceToPlane(P_c);
  result.px = *px;
  if (!px->allFinite() || px->x() < -0.5 || px->y() < -0.5 || px->x() > width_ - 0.5 ||
      px->y() > height_ - 0.5) {
    return result;
  }
  result.visibility = scene_->isSegmentFree(T_w_c.translation(), X_w) ? Visibility::kVisible
                                                                       : Visibility::kOccluded;
  return result;
}

PointProjection Renderer::projectPoint(const Eigen::Isometry3d& T_w_c,
                                       const Eigen::Vector3d& X_w) const {
  Eigen::Vector2d px;
  bool projectable = false;
  return classify(T_w_c, X_w, &px, &projectable);
}

PointProjection Renderer::projectPointRollingShutter(const PoseFunction& T_w_c_at,
                                                     double t_frame_s, double readout_s,
                                                     const Eigen::Vector3d& X_w) const {
  double t = t_frame_s;
  Eigen::Vector2d px;
  bool projectable = false;
  PointProjection result = classify(T_w_c_at(t), X_w, &px, &projectable);
  for (int it = 0; it < kMaxRollingShutterIterations && projectable; ++it) {
    const double t_next = rowTime(t_frame_s, readout_s, px.y());
    const bool converged = std::abs(t_next - t) < 1e-12;
    t = t_next;
    result = classify(T_w_c_at(t), X_w, &px, &projectable);
    if (converged) break;
  }
  result.t_s = t;
  return result;
}

}  // namespace vins::render

#pragma once
/// @file
/// @brief Visual factors of the sliding window: a feature l first seen in frame i (where its
/// inverse depth lambda lives) and observed again in frame j (paper eq. 16-17, Yibin Wu's
/// derivation, eqs 50-60).
///
/// Point chain (frames in the names; x_i is the ray of the first observation):
///
///     P_ci = x_i / lambda                       point in camera i
///     P_bi = R_b_c P_ci + p_b_c                 in body i
///     P_w  = R_w_bi P_bi + p_w_bi               in the world
///     P_bj = R_w_bj^T (P_w - p_w_bj)            in body j
///     P_cj = R_b_c^T (P_bj - p_b_c)             in camera j            (eq. 50, second line)
///
/// Residual models (both whitened by the scalar square-root information s, default 460 / 1.5: a
/// 1.5 px standard deviation at the virtual focal length, Cui Huakun's notes, section 3 "协方差"):
///
///  - unit sphere (the paper, primary): r = s B^T (P_cj / |P_cj| - u_j), u_j the unit measured ray
///    and B = [b1 b2] an orthonormal basis of the tangent plane at u_j. Works for any ray,
///    including fisheye rays at or behind 90 degrees.
///  - normalized plane (the original's code): r = s (P_cj.xy / P_cj.z - m_j.xy), m_j = (x, y, 1).
///
/// Jacobians (right perturbation R <- R (I + [dtheta]x), p <- p + dp; eqs 56-60 re-derived):
///
///     dP_cj/dp_w_bi    =  R_c_w_j                         with R_c_w_j = R_b_c^T R_w_bj^T
///     dP_cj/dtheta_i   = -R_c_w_j R_w_bi [P_bi]x
///     dP_cj/dp_w_bj    = -R_c_w_j
///     dP_cj/dtheta_j   =  R_b_c^T [P_bj]x
///     dP_cj/dp_b_c     =  R_b_c^T (R_w_bj^T R_w_bi - I)
///     dP_cj/dtheta_b_c =  [P_cj]x - R_c_ci [P_ci]x         with R_c_ci = R_c_w_j R_w_bi R_b_c
///     dP_cj/dlambda    = -R_c_ci x_i / lambda^2
///     sphere:  dr/dP_cj = s B^T (I - n n^T) / |P_cj|,  n = P_cj / |P_cj|
///     plane:   dr/dP_cj = s [1/z 0 -x/z^2; 0 1/z -y/z^2]
///
/// Pose blocks are [p q] (7, PoseManifold); tangent Jacobians are converted with ambientJacobian().

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vins/estimator/solver_terms.h"

namespace vins::estimator {

/// @brief 460 / 1.5: the original's visual square-root information (1.5 px at focal length 460).
inline constexpr double kDefaultVisualSqrtInfo = 460.0 / 1.5;

/// @brief How the 2-D visual residual is formed from the predicted point in camera j.
enum class VisualResidualModel {
  kUnitSphere,       ///< s B^T (P/|P| - u_j): the paper's eq. 17, any camera model
  kNormalizedPlane,  ///< s (P.xy/P.z - m_j.xy): the original code's default
};

/// @brief An orthonormal basis [b1 b2] (3x2) of the plane orthogonal to the unit vector @p u.
/// Deterministic: b1 = normalize(u x a), a = e_z unless u is within ~8 degrees of it (then e_x);
/// b2 = u x b1, so (b1, b2, u) is right-handed.
Eigen::Matrix<double, 3, 2> tangentBasis(const Eigen::Vector3d& u);

/// @brief Visual factor between the first observation (frame i) and an observation in frame j.
/// Parameter blocks: pose_i [p_w_bi q_w_bi] (7), pose_j (7), extrinsic [p_b_c q_b_c] (7),
/// inverse depth lambda (1). Residual: 2.
class ProjectionFactor final : public ceres::SizedCostFunction<2, 7, 7, 7, 1>,
                               public TangentJacobianSource {
 public:
  /// @param ray_i first observation; the point in camera i is ray_i / lambda. Pass the normalized
  ///        point (x, y, 1) for the original's inverse z-depth, or a unit ray for inverse range.
  /// @param ray_j observation in frame j: (x, y, 1) or any ray (normalized inside for the sphere;
  ///        for the plane model it must have z != 0 and is divided by z).
  /// @param sqrt_info scalar square-root information per unit of the tangent / normalized plane.
  ProjectionFactor(const Eigen::Vector3d& ray_i, const Eigen::Vector3d& ray_j,
                   VisualResidualModel model = VisualResidualModel::kUnitSphere,
                   double sqrt_info = kDefaultVisualSqrtInfo);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  /// @brief The same with the pose Jacobians 2x6 in the tangent (dp, dtheta).
  bool evaluateWithTangentJacobians(double const* const* parameters, double* residuals,
                                    double** tangent_jacobians) const override;

  /// @brief The predicted point in camera j (P_cj) for the given blocks; for tests and outlier
  /// checks (its depth tells whether the point is in front).
  static Eigen::Vector3d pointInCameraJ(const double* pose_i, const double* pose_j,
                                        const double* ex_pose, double inv_depth,
                                        const Eigen::Vector3d& ray_i);

 private:
  template <bool kTangent>
  bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const;

  Eigen::Vector3d ray_i_;
  Eigen::Vector3d meas_j_;  ///< unit ray (sphere) or (x/z, y/z, 1) (plane)
  Eigen::Matrix<double, 3, 2> basis_j_;
  VisualResidualModel model_;
  double sqrt_info_;
};

/// @brief One observation for the time-offset factor.
struct TimedObservation {
  Eigen::Vector3d point{0.0, 0.0, 1.0};  ///< undistorted normalized point (x, y, 1)
  Eigen::Vector2d velocity{0.0, 0.0};    ///< d(x, y)/dt of the point [normalized units / s]
  double row_px = 0.0;                   ///< image row of the (distorted) feature [px]
  /// The time offset with which this frame's state time was chosen: the frame's pose (and its
  /// IMU preintegration boundary) is at stamp + td_ref_s. 0 if the window puts states at stamps.
  double td_ref_s = 0.0;
};

/// @brief Rolling-shutter readout: a feature in row v is taken at stamp + td + readout_s (v -
/// rows/2) / rows on the IMU clock (the middle row at stamp + td). readout_s = 0: global shutter.
struct RollingShutter {
  double readout_s = 0.0;  ///< `rolling_shutter_tr`: time to read the whole frame [s]
  double rows = 480.0;     ///< image height [px]
};

/// @brief Visual factor with the camera-IMU time offset td (and the rolling-shutter row time) as
/// an extra parameter block (Cui Huakun's notes, section 3, ProjectionTdFactor).
///
/// Timing model (IMU clock; td is the variable, "image stamp + td = IMU-clock time"). The
/// observation of frame k in row v was taken at t_f = stamp_k + td + tr (v - rows/2) / rows, but
/// the state of frame k is at t_s = stamp_k + td_ref_k. To first order in the feature's image
/// velocity the point at the state time is
///
///     m_k(td) = m_k - shift_k(td) [v_k; 0],   shift_k(td) = td + tr (v - rows/2)/rows - td_ref_k,
///
/// which is exact (not merely unbiased) when the image motion is linear over |shift|. Both
/// observations are moved; the point in camera i is m_i(td) / lambda (inverse z-depth), and the
/// measurement in frame j is m_j(td). The residual is then the one of ProjectionFactor with
/// ray_i = m_i(td) and ray_j = m_j(td), except that the sphere model keeps the tangent basis B
/// fixed at the un-shifted measured ray (B does not depend on td, so dB/dtd is not needed; the
/// residual is still zero exactly when the predicted ray equals m_j(td)).
///
///     dr/dtd = dr/dP_cj R_c_ci (-[v_i; 0]) / lambda  -  dr/du_j du_j/dtd
///     sphere:  du_j/dtd = -(I - u u^T)/|m_j| [v_j; 0];   plane: d(m_j.xy)/dtd = -v_j
///
/// Unlike the original, the row-time term is part of the model whether or not td is estimated
/// (hold the td block constant to use the rolling-shutter correction with a fixed td).
///
/// Parameter blocks: pose_i (7), pose_j (7), extrinsic (7), inverse depth (1), td [s] (1).
class ProjectionTdFactor final : public ceres::SizedCostFunction<2, 7, 7, 7, 1, 1>,
                                 public TangentJacobianSource {
 public:
  ProjectionTdFactor(const TimedObservation& obs_i, const TimedObservation& obs_j,
                     const RollingShutter& rolling_shutter = RollingShutter{},
                     VisualResidualModel model = VisualResidualModel::kUnitSphere,
                     double sqrt_info = kDefaultVisualSqrtInfo);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  /// @brief The same with the pose Jacobians 2x6 in the tangent (dp, dtheta).
  bool evaluateWithTangentJacobians(double const* const* parameters, double* residuals,
                                    double** tangent_jacobians) const override;

  /// @brief shift_i(td) = t_f - t_s of the first observation [s]: how long after its frame's
  /// state time the feature was taken (negative: before).
  double shiftI(double td_s) const { return td_s + row_time_i_ - td_ref_i_; }
  /// @brief shift_j(td) of the observation in frame j [s].
  double shiftJ(double td_s) const { return td_s + row_time_j_ - td_ref_j_; }

 private:
  template <bool kTangent>
  bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const;

  Eigen::Vector3d point_i_, point_j_;
  Eigen::Vector3d vel_i_, vel_j_;   ///< (v_x, v_y, 0)
  double row_time_i_, row_time_j_;  ///< tr (v - rows/2) / rows
  double td_ref_i_, td_ref_j_;
  Eigen::Matrix<double, 3, 2> basis_j_;
  VisualResidualModel model_;
  double sqrt_info_;
};

}  // namespace vins::estimator

#pragma once
/// @file
/// @brief Visual-inertial alignment (paper section V-B; Yibin Wu's derivation, eqs 28-33; Cui
/// Huakun's notes, section 5.4): gyroscope bias from the SfM rotations, then velocities, gravity
/// and metric scale by linear least squares, then gravity refinement on its 2-DOF tangent plane;
/// and the rotation that takes the SfM frame c0 to the gravity-aligned world.
///
/// Frames and symbols. c0 is the SfM reference frame (any camera frame; VINS uses frame l). For
/// window frame k: R_c0_b[k] = R_c0_c[k] R_b_c^T (body into c0, eq. 6), p_c0_c[k] the camera
/// centre in c0 up to the scale s (metric p = s pbar), imu_from_prev the preintegration from frame
/// k-1 to frame k (VINS' storage: pre_integrations[k] and ImageFrame::pre_integration), unused
/// for k = 0. Body positions follow eq. 6: s pbar_c0_b[k] = s pbar_c0_c[k] - R_c0_b[k] p_b_c.
///
/// Gravity sign: g_c0 here is the gravitational acceleration acting on bodies expressed in c0,
/// the convention of preintegration.h (g_w = [0, 0, -g] in the world). The derivations' g^{c0} is
/// the opposite vector (VINS' G, "up"); every equation below is the derivations' with
/// g^{c0} = -g_c0.
///
/// Measurement model between frames k and k+1 (T = sumDt of frame k+1's imu_from_prev,
/// R_k = R_c0_b[k], pbar_k = p_c0_c[k]):
///   alpha = R_k^T (s (pbar_{k+1} - pbar_k) - R_{k+1} p_b_c + R_k p_b_c - R_k v_k T
///                  - 1/2 g_c0 T^2)
///   beta  = R_k^T (R_{k+1} v_{k+1} - R_k v_k - g_c0 T)
/// with v_k the velocity of body k in its own frame. Rearranged (eqs 30-31), position rows:
///   -T v_k - 1/2 R_k^T T^2 g_c0 + R_k^T (pbar_{k+1} - pbar_k) s
///       = alpha - p_b_c + R_k^T R_{k+1} p_b_c
/// velocity rows:
///   -v_k + R_k^T R_{k+1} v_{k+1} - R_k^T T g_c0 = beta
/// Unknowns x = [v_0 .. v_n, g_c0, 100 s] (eq. 32): like the original, the scale column is
/// divided by kScaleConditioning (the SfM's unit-baseline positions make the scale column small
/// next to the others; the factor balances the columns). The system is solved by column-pivoting
/// QR of the stacked equations (the original forms the normal equations and uses LDLT; the
/// solution is the same, QR keeps the full precision of exact inputs). As in the original the
/// equations are unweighted and the accelerometer bias is taken as zero (the preintegration's
/// linearization point).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "vins/estimator/preintegration.h"

namespace vins::estimator {

/// @brief Scale unknown conditioning: the solver's unknown is kScaleConditioning * s (the
/// original's division of the scale column by 100).
constexpr double kScaleConditioning = 100.0;
/// @brief The linear solution is rejected when | |g_c0| - g_norm | exceeds this [m/s^2] (the
/// original's 1.0), before refinement.
constexpr double kGravityNormTolerance = 1.0;
/// @brief Gravity refinement iterations on the tangent plane (the original's 4).
constexpr int kGravityRefinementIterations = 4;

/// @brief One window frame for the alignment (see the file comment).
struct AlignmentFrame {
  Eigen::Matrix3d R_c0_b = Eigen::Matrix3d::Identity();  ///< body k into c0 (R_c0_c R_b_c^T)
  Eigen::Vector3d p_c0_c = Eigen::Vector3d::Zero();      ///< camera centre in c0, up to scale
  /// @brief Preintegration from frame k-1 to frame k (ignored for the first frame). Not owned.
  const Preintegration* imu_from_prev = nullptr;
};

/// @brief How the unknown scale enters the linear system.
enum class ScaleFormulation {
  /// The original (Yibin Wu's derivation, eqs 30-31): s multiplies the SfM displacements, which are
  /// then regressors. Their noise biases the least-squares scale towards zero (regression
  /// dilution): measured on generated windows of 1 s with 0.5 px pixel noise, -8 % to -60 %.
  kScale,
  /// The same equations multiplied by lambda = 1/s, with v' = lambda v and g' = lambda g_c0 as
  /// unknowns: the SfM displacements become the observations (right-hand side) and the
  /// regressors are the IMU terms, far less noisy; s = 1/lambda. Exact on exact data, like kScale.
  kInverseScale,
};

/// @brief Why an alignment failed.
enum class AlignmentStatus {
  kOk,
  kTooFewFrames,         ///< fewer than two frames, or a missing preintegration
  kGravityNormMismatch,  ///< linear |g_c0| farther than kGravityNormTolerance from g_norm
  kNonPositiveScale,     ///< scale <= 0 (linear solution or after refinement)
  kNotFinite,            ///< the least-squares solution is not finite (degenerate system)
};
/// @brief A short English name of @p status.
const char* alignmentStatusName(AlignmentStatus status);

/// @brief Result of linearAlignment.
struct AlignmentResult {
  AlignmentStatus status = AlignmentStatus::kTooFewFrames;
  bool ok() const { return status == AlignmentStatus::kOk; }
  std::string message;                             ///< details of a failure
  double scale = 0.0;                              ///< metric = scale * SfM units
  Eigen::Vector3d g_c0 = Eigen::Vector3d::Zero();  ///< refined gravity (|g_c0| = g_norm) in c0
  Eigen::Vector3d g_c0_linear = Eigen::Vector3d::Zero();  ///< unconstrained linear estimate
  double scale_linear = 0.0;                              ///< scale of the linear solution
  /// Relative standard deviation of the refined scale, sqrt(Cov_ss) / s, from the last
  /// refinement solve with its noise level estimated from the residual (see refineGravity).
  double scale_rel_std = 0.0;
  std::vector<Eigen::Vector3d> v_b;  ///< velocity of body k in body frame k [m/s]
};

/// @brief Gyroscope bias from the rotations (Yibin Wu's derivation, eqs 28-29; Cui Huakun's notes,
/// eqs 31-33): for each consecutive pair, with gamma the preintegrated rotation and
/// J = d theta / d bg of its Jacobian,
///   gamma ⊗ Exp(J (bg - bg_lin)) = R_c0_b[k]^T R_c0_b[k+1]
/// linearized as J (bg - bg_lin) = Log(gamma^-1 ⊗ q_bk_bk+1) (the derivations write 2 vec(.), the
/// same to first order), stacked over the window and solved by least squares (normal equations,
/// LDLT, as the original).
/// @param bg the ABSOLUTE bias estimate (each preintegration's own linearization point is taken
///        into account; the original's delta is bg - bg_lin when all share one). The caller then
///        re-propagates the preintegrations with it; one more pass removes the second-order
///        error of the linearization if the bias was large.
/// @return false with fewer than two frames or a missing preintegration.
bool solveGyroscopeBias(const std::vector<AlignmentFrame>& frames, Eigen::Vector3d* bg);

/// @brief Velocities, gravity and scale (eqs 30-31), then refineGravity; see the file comment
/// (kScale) and ScaleFormulation (kInverseScale).
/// Fails (status, message) when the linear |g_c0| is off by more than kGravityNormTolerance, or
/// the scale is not positive, before or after the refinement.
/// @param p_b_c  camera centre in the body frame (VINS tic).
/// @param g_norm the known gravity magnitude [m/s^2].
AlignmentResult linearAlignment(const std::vector<AlignmentFrame>& frames,
                                const Eigen::Vector3d& p_b_c, double g_norm,
                                ScaleFormulation formulation = ScaleFormulation::kScale);

/// @brief Gravity refinement (Yibin Wu's derivation, eq. 33; Cui Huakun's notes, eqs 37-39):
/// g_c0 = g_norm ĝ + [b1 b2] w with b1, b2 an orthonormal basis of the tangent plane at ĝ; the
/// linear system of linearAlignment is solved again with (w, v, s) as unknowns and
/// ĝ <- normalize(g_norm ĝ + [b1 b2] w), kGravityRefinementIterations times (as the original).
/// Velocities and scale are those of the last solve. @p g_c0 is the initial estimate in, the
/// refined gravity out.
AlignmentResult refineGravity(const std::vector<AlignmentFrame>& frames,
                              const Eigen::Vector3d& p_b_c, double g_norm, Eigen::Vector3d g_c0,
                              ScaleFormulation formulation = ScaleFormulation::kScale);

/// @brief Orthonormal basis [b1 b2] of the plane orthogonal to @p g (b1, b2, g/|g| right-handed).
Eigen::Matrix<double, 3, 2> gravityTangentBasis(const Eigen::Vector3d& g);

/// @brief Rotation R_w_c0 from the SfM frame to the gravity-aligned world frame (paper V-B-4).
/// @p g_c0 is the gravitational acceleration in c0 (pointing down, this file's convention):
/// R_w_c0 g_c0 = (0, 0, -|g_c0|), i.e. the world's z axis points up (VINS' g2R maps its "up"
/// vector G to +z: the same rotation).
/// Yaw: of the rotations that level g, the one whose product R_w_c0 * R_c0_ref has zero yaw,
/// yaw being the first angle of the z-y-x (yaw-pitch-roll) Euler decomposition,
/// atan2(R(1,0), R(0,0)). With the default @p R_c0_ref = I the yaw of R_w_c0 itself is zero (the
/// original's g2R); the estimator passes R_c0_b[0] to make the first body's yaw zero (as the
/// original's visualInitialAlign does).
Eigen::Matrix3d rotationFromGravity(const Eigen::Vector3d& g_c0,
                                    const Eigen::Matrix3d& R_c0_ref = Eigen::Matrix3d::Identity());

/// @brief Yaw of a rotation matrix: atan2(R(1,0), R(0,0)) [rad] (z-y-x decomposition).
double yawOf(const Eigen::Matrix3d& R);

/// @brief IMU excitation: the sample standard deviation (N-1) over the window of the average
/// specific force of each interval, beta / sumDt (the original's check in initialStructure).
/// The original never resets its accumulator between uses and has its rejection (below 0.25)
/// commented out; this computes it from scratch and leaves the decision to the caller.
/// Returns 0 with fewer than two intervals.
double imuExcitation(const std::vector<AlignmentFrame>& frames);

/// @brief The original's (disabled) excitation threshold [m/s^2], for a caller that wants it.
constexpr double kMinImuExcitation = 0.25;

}  // namespace vins::estimator

#pragma once
/// @file
/// @brief Marginalization of the sliding window into a linear prior (Yibin Wu's derivation,
/// eqs 61-64; Cui Huakun's notes, section 6).
///
/// Given residual blocks r_k(x) (any ceres::CostFunction, optionally robustified by a
/// ceres::LossFunction) over parameter blocks split into "dropped" (x_m) and "kept" (x_r):
///
///  1. preMarginalize(): evaluates every r_k and its Jacobians at the current values (the
///     linearization point x0), robustified as Ceres' Corrector does (below), and copies x0.
///  2. marginalize(): converts Jacobians to the tangent spaces (pose blocks: J_ambient *
///     PlusJacobian, 6 columns), accumulates H = sum J^T J, b = -sum J^T r (eq. 43; order: dropped
///     blocks first, eq. 61), takes the Schur complement (eq. 62)
///
///         H* = H_rr - H_rm H_mm^+ H_mr,     b* = b_r - H_rm H_mm^+ b_m,
///
///     with H_mm^+ the pseudo-inverse of H_mm: dropped scalar blocks that share no residual with
///     another one (inverse depths) form a diagonal part of H_mm and are eliminated first (1/h,
///     or 0 at or below drop_eigenvalue_threshold); the rest of H_mm (pose and speed-bias) by an
///     eigen-decomposition whose eigenvalues <= drop_eigenvalue_threshold are treated as zero (a
///     gauge freedom or an unobserved feature makes H_mm singular). Then H* is factorized as
///     H* = P^T L D L^T P (LDLT with pivoting) = J*^T J* with J* = D^(1/2) L^T P and
///     r* = -D^(-1/2) L^-1 P b*, keeping only the pivots > prior_eigenvalue_threshold (the prior has
///     rank(H*) rows). Then |r* + J* dx_r|^2 = dx_r^T H* dx_r - 2 b*^T dx_r + const: the
///     Gauss-Newton model of the dropped terms minimized over dx_m (eq. 64).
///
/// Robust loss (Ceres' Corrector, Triggs et al. "Bundle adjustment - a modern synthesis" 4.3): for
/// s = |r|^2 and rho = [rho(s), rho'(s), rho''(s)],
///
///     alpha = 1 - sqrt(1 + 2 s rho''/rho')   (alpha = 0 if s = 0 or rho'' <= 0),
///     r~ = sqrt(rho') / (1 - alpha) r,    J~ = sqrt(rho') (I - alpha r r^T / s) J,
///
/// so that J~^T J~ and J~^T r~ are rho's Gauss-Newton Hessian (with the second-order term when
/// rho'' > 0) and gradient. The Cauchy loss of the original has rho'' < 0: plain sqrt(rho').
///
/// The sliding window (not in this file) uses the API so:
///
///  - MARGIN_OLD (the second newest frame is a keyframe): build a MarginalizationInfo with
///      (a) the previous prior, if any: a MarginalizationFactor over prior->parameter_blocks, drop
///          set prior->indicesOf({pose_0, speed_bias_0});
///      (b) the IMU factor between frames 0 and 1, drop set {0, 1} (pose_0, speed_bias_0);
///      (c) every visual factor of the features whose first observation is frame 0 (with its
///          loss), drop set {0, 3} (pose_0 and the inverse depth; a ProjectionTdFactor likewise);
///     then preMarginalize(), marginalize(); the window shifts its arrays (frame k+1 -> k) and
///     builds the address map: for k in 1..N: addr(pose_k) -> addr(pose_{k-1}), same for
///     speed_bias; extrinsic and td map to themselves. The new prior is
///     marginalize()->withShiftedAddresses(map), and next time a MarginalizationFactor on it is
///     added to the problem over its parameter_blocks.
///  - MARGIN_SECOND_NEW (not a keyframe): the second newest frame N-1's visual terms are simply
///     discarded (not marginalized) and its IMU preintegration is merged into the next one. Only if
///     the previous prior involves pose_{N-1}: build a MarginalizationInfo with just that prior,
///     drop set prior->indicesOf({pose_{N-1}}) (its speed_bias is never in a prior while the
///     window is full), marginalize, and shift with pose_N -> pose_{N-1}, all other kept blocks
///     to themselves.
///
/// FEJ: as in the original (Cui Huakun's notes, section 6.4), the kept states are later
/// relinearized by the other factors while the prior stays linearized at x0; MarginalizationFactor
/// evaluates r* + J* Minus(x, x0) with the exact derivative of Minus, it does not re-expand J*.

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <Eigen/Core>
#include <memory>
#include <unordered_map>
#include <vector>

namespace vins::estimator {

/// @brief How a parameter block is perturbed in the marginalization.
enum class BlockKind {
  kEuclidean,  ///< x + dx, tangent size = block size
  kPose,       ///< PoseManifold [p q]: 7 ambient, 6 tangent; dx = PoseManifold::Minus(x, x0)
};

/// @brief One residual block to marginalize: the cost function, its loss (may be null), its
/// parameter block addresses (as in ceres::Problem::AddResidualBlock) and the indices, into
/// parameter_blocks, of the blocks to drop.
struct ResidualBlockInfo {
  std::shared_ptr<const ceres::CostFunction> cost_function;
  std::shared_ptr<const ceres::LossFunction> loss_function;  ///< null: plain squares
  std::vector<double*> parameter_blocks;
  std::vector<int> drop_set;
};

/// @brief The linear prior left by a marginalization, with the bookkeeping the window needs: the
/// kept blocks, their kinds and linearization points, and J*, r* in their tangent coordinates.
/// Plain data; MarginalizationFactor evaluates it.
struct MarginalizationPrior {
  std::vector<double*> parameter_blocks;  ///< kept blocks (addresses for the next problem)
  std::vector<int> block_sizes;           ///< ambient sizes
  std::vector<int> tangent_sizes;         ///< 6 for poses, else the block size
  std::vector<int> tangent_offsets;       ///< column of each block in J
  std::vector<BlockKind> kinds;
  std::vector<Eigen::VectorXd> linearization_points;  ///< x0 per kept block (ambient)
  Eigen::MatrixXd J;                                  ///< J*: rank(H*) x sum(tangent_sizes)
  Eigen::VectorXd r;                                  ///< r*: rank(H*)
  /// J*^T J* (sum(tangent_sizes) square), formed once for WindowSolver; may be left empty.
  Eigen::MatrixXd JtJ;

  int tangentSize() const;
  /// @brief Indices into parameter_blocks of the given addresses (the drop set when this prior is
  /// itself marginalized again); addresses not in the prior are ignored.
  std::vector<int> indicesOf(const std::vector<const double*>& addresses) const;
  /// @brief The same prior over relocated blocks: every kept address must be a key of
  /// @p new_address (map a block to itself if it does not move); throws std::invalid_argument
  /// otherwise, because a stale address would silently constrain the wrong state.
  MarginalizationPrior withShiftedAddresses(
      const std::unordered_map<const double*, double*>& new_address) const;
  /// @brief dx = [Minus(x_k, x0_k)]_k for the block values @p values (one pointer per kept block,
  /// in order): PoseManifold::Minus for poses, x - x0 otherwise. False if a pose is a half turn
  /// away from its linearization point (outside the chart).
  bool delta(double const* const* values, Eigen::VectorXd* dx) const;
  /// @brief 0.5 |r* + J* dx|^2 at the values currently stored in parameter_blocks (Ceres' cost).
  double cost() const;
};

/// @brief Collects residual blocks, linearizes them and Schur-complements the dropped blocks.
class MarginalizationInfo {
 public:
  struct Options {
    /// Eigenvalues of H_mm at or below this are treated as zero in its pseudo-inverse (the
    /// original's 1e-8). Absolute: the whitened problem has H entries >> 1.
    double drop_eigenvalue_threshold = 1e-8;
    /// Eigenvalues of H* at or below this are dropped from the prior (the original's 1e-8).
    double prior_eigenvalue_threshold = 1e-8;
  };

  MarginalizationInfo() = default;
  explicit MarginalizationInfo(const Options& options) : options_(options) {}

  /// @brief Adds a residual block. Checks sizes against the cost function; throws
  /// std::invalid_argument on a mismatch or an out-of-range drop index.
  void addResidualBlock(ResidualBlockInfo info);
  /// @brief Convenience overload.
  void addResidualBlock(std::shared_ptr<const ceres::CostFunction> cost_function,
                        std::shared_ptr<const ceres::LossFunction> loss_function,
                        std::vector<double*> parameter_blocks, std::vector<int> drop_set);
  /// @brief Overrides the kind of a block (default: kPose for 7-dimensional blocks, else
  /// kEuclidean, like the original).
  void setBlockKind(const double* block, BlockKind kind);

  /// @brief Evaluates every residual block at the current values (robustified) and copies the
  /// parameter values as the linearization point. Throws std::runtime_error if a cost function
  /// fails to evaluate.
  void preMarginalize();
  /// @brief Builds the prior over the kept blocks (in order of first appearance). Requires
  /// preMarginalize(). A block is dropped if any residual block lists it in its drop set.
  MarginalizationPrior marginalize() const;

  /// @brief Number of residual blocks added.
  size_t numResidualBlocks() const { return blocks_.size(); }

 private:
  struct Evaluated {
    Eigen::VectorXd residual;
    std::vector<Eigen::MatrixXd> tangent_jacobians;  // per parameter block
    // A block given by its normal equations (NormalEquationSource, no loss): J^T J and J^T r
    // over its blocks' tangent columns in order, instead of the rows above.
    bool dense = false;
    Eigen::MatrixXd JtJ;
    Eigen::VectorXd Jtr;
    std::vector<int> local_offset;
  };

  BlockKind kindOf(const double* block, int size) const;

  Options options_;
  std::vector<ResidualBlockInfo> blocks_;
  std::unordered_map<const double*, BlockKind> kind_override_;
  std::vector<Evaluated> evaluated_;
  std::vector<const double*> order_;  // unique blocks in order of first appearance
  std::unordered_map<const double*, int> block_size_;
  std::unordered_map<const double*, Eigen::VectorXd> x0_;
  bool linearized_ = false;
};

}  // namespace vins::estimator

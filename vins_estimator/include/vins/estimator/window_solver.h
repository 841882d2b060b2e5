#pragma once
/// @file
/// @brief The sliding window's nonlinear least squares (the VINS-Mono T-RO paper, section VI,
/// eq. 14) and the solver written for its shape.
///
/// The problem has two kinds of blocks. State blocks (poses, speed-biases, the extrinsic, the time
/// offset: some 170 tangent columns) form a small dense system. Scalar blocks (the inverse depths,
/// a few hundred) each sit in the visual terms of one feature only, so their part of the Hessian
/// is diagonal and they are eliminated in closed form (the Schur complement, as Ceres' DENSE_SCHUR
/// does). Residual blocks are ceres::CostFunction objects (the factors of this package) with an
/// optional ceres::LossFunction, so the same problem can be handed to Ceres (solveWithCeres) or to
/// WindowSolver, and both see the same factors.
///
/// A cost function that is also a TangentJacobianSource gives WindowSolver its tangent Jacobians
/// directly; one that is a NormalEquationSource (and has no loss function and no eliminated block)
/// gives its J^T J and J^T r instead of its rows (solver_terms.h).
///
/// WindowSolver is a trust-region dogleg (Powell's, as the original's ceres::DOGLEG): Jacobi
/// column scaling, the Gauss-Newton step from the Schur-reduced normal equations with a small
/// Levenberg-Marquardt regularization for solvability, the Cauchy point, and the dogleg path
/// between them cut at the trust radius. The radius grows (to at least 3 |step|) when the model
/// predicts the decrease well (ratio > 3/4) and halves when it does not (ratio < 1/4); a step is
/// taken when the cost decreases by more than 1e-3 of the predicted decrease (Nocedal and Wright,
/// Numerical Optimization, algorithm 4.1 and section 4.1). It exists because Ceres spent a third of
/// the run on a problem this small: the generic Schur eliminator (Ceres 2.1 has no specialization
/// for scalar eliminated blocks), its per-solve preprocessing and its per-block bookkeeping.
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <chrono>
#include <cstddef>
#include <unordered_map>
#include <vector>

#include "vins/estimator/solver_terms.h"

namespace vins::estimator {

/// @brief The window problem: blocks and residual blocks, as pointers to the caller's values.
/// Nothing is owned: the cost functions, loss functions and manifolds outlive the problem.
class WindowProblem {
 public:
  /// @brief A block of the dense system; @p manifold null for a Euclidean block.
  void addStateBlock(double* values, int size, const ceres::Manifold* manifold = nullptr);
  /// @brief A scalar block eliminated in closed form. A residual block may hold at most one.
  void addEliminatedBlock(double* value);
  /// @brief Holds a block at its value (it takes no columns).
  void setConstant(double* values);
  /// @brief A residual block over @p blocks, in the order @p cost takes them; each block added
  /// before. @p loss may be null.
  void addResidualBlock(const ceres::CostFunction* cost, const ceres::LossFunction* loss,
                        const std::vector<double*>& blocks);

  int numResidualBlocks() const { return static_cast<int>(residuals_.size()); }
  /// @brief Residual block @p i at the blocks' current values (no Jacobians, no loss); false
  /// when it cannot be evaluated.
  bool evaluateResidual(int i, double* residuals) const;
  bool hasBlock(const double* values) const { return index_.count(values) != 0; }

  struct Block {
    double* values = nullptr;
    int size = 0;
    int tangent_size = 0;
    const ceres::Manifold* manifold = nullptr;
    bool constant = false;
    bool eliminated = false;
  };
  struct Residual {
    const ceres::CostFunction* cost = nullptr;
    const ceres::LossFunction* loss = nullptr;
    int first = 0;  ///< its blocks: block_ids()[first, first + count)
    int count = 0;
  };
  const std::vector<Block>& blocks() const { return blocks_; }
  const std::vector<Residual>& residuals() const { return residuals_; }
  const std::vector<int>& blockIds() const { return block_ids_; }

 private:
  int add(double* values, int size, const ceres::Manifold* manifold, bool eliminated);

  std::vector<Block> blocks_;
  std::vector<Residual> residuals_;
  std::vector<int> block_ids_;
  std::unordered_map<const double*, int> index_;
};

struct WindowSolverOptions {
  int max_num_iterations = 8;
  /// Converged when an accepted step changes the cost by less than this fraction of it.
  double function_tolerance = 1e-6;
  /// Converged when the largest gradient component is below this.
  double gradient_tolerance = 1e-10;
  /// Converged when |step| <= this * (|x| + this).
  double parameter_tolerance = 1e-8;
  /// Wall-clock limit of one solve [s]; 0: none (only max_num_iterations bounds it).
  double max_solver_time_s = 0.0;
  double initial_trust_region_radius = 1e4;
  double max_trust_region_radius = 1e16;
  double min_trust_region_radius = 1e-32;
  /// A step is taken when (actual decrease) / (model decrease) exceeds this.
  double min_relative_decrease = 1e-3;
  /// Levenberg-Marquardt weight of the Gauss-Newton step: (J^T J + mu diag(J^T J)) (scaled);
  /// raised tenfold while the reduced system is not positive definite.
  double gauss_newton_mu = 1e-8;
  double max_gauss_newton_mu = 1e-2;
};

enum class WindowSolverTermination {
  kNoConvergence,       ///< max_num_iterations or the time limit reached
  kConverged,           ///< function, gradient or parameter tolerance met
  kFailure,             ///< the cost could not be evaluated at the initial values
};

struct WindowSolverSummary {
  WindowSolverTermination termination = WindowSolverTermination::kFailure;
  int iterations = 0;        ///< steps tried
  int accepted_steps = 0;
  int linearizations = 0;    ///< evaluations with Jacobians
  double initial_cost = 0.0; ///< 0.5 sum rho(|r|^2), as Ceres reports it
  double final_cost = 0.0;
};

/// @brief Solves a WindowProblem in place (the caller's block values hold the result) and, on
/// request, gives the Gauss-Newton information of the solution.
class WindowSolver {
 public:
  explicit WindowSolver(const WindowProblem& problem);

  WindowSolverSummary solve(const WindowSolverOptions& options);

  /// @brief Columns of the free (not constant, not eliminated) state blocks, in the order added.
  int numStateColumns() const { return num_cols_; }
  /// @brief The first column of a free state block, -1 for any other.
  int stateColumn(const double* values) const;
  /// @brief J^T J at the blocks' current values (loss functions applied as in the solve: Triggs'
  /// correction), the eliminated blocks Schur-complemented out; an eliminated block without
  /// information (J^T J <= 1e-12) is left out. False when a residual cannot be evaluated.
  bool reducedHessian(Eigen::MatrixXd* S);

 private:
  bool evaluateCost(const std::vector<double>& x, double* cost);
  bool linearize(bool scale);
  /// Builds and factors S = H_xx + mu D - H_xd H_dd^-1 H_dx (lower triangle) and its right-hand
  /// side; solves the Gauss-Newton step. False when S is not positive definite.
  bool gaussNewtonStep(double mu, bool regularize, Eigen::VectorXd* step);
  void buildReducedSystem(double mu, bool regularize, double min_info, Eigen::MatrixXd* S,
                          Eigen::VectorXd* rhs, Eigen::VectorXd* h_dd) const;
  /// |J s|^2 for a step s over all columns (states, then eliminated blocks).
  double jacobianNormSq(const Eigen::VectorXd& s) const;
  void retract(const Eigen::VectorXd& delta, std::vector<double>* out) const;
  const double* const* parameterPointers(int residual, const std::vector<double>& x);
  /// Calls f(residual, rows, block, tangent size, offset in jac_) for every stored row Jacobian.
  template <class F>
  void forEachJacobian(F&& f) const;
  /// Calls f(term, slot, block, first local column) for every free block of every dense term.
  template <class F>
  void forEachDenseBlock(F&& f) const;

  const WindowProblem& problem_;
  int num_cols_ = 0;     ///< free state tangent columns
  int num_elim_ = 0;     ///< free eliminated blocks
  std::vector<int> offset_;   ///< per block: start of its values in x_
  std::vector<int> col_;      ///< per block: first column (states), N + index (eliminated), -1
  std::vector<int> res_off_;  ///< per residual: start of its values in res_
  std::vector<int> jac_off_;  ///< per (residual, block) slot: its tangent Jacobian in jac_, -1
  std::vector<int> elim_slot_;  ///< per residual: the slot of its eliminated block, -1
  std::vector<std::vector<int>> elim_residuals_;  ///< per eliminated block: its residuals
  /// The residuals of the eliminated blocks as the Schur complement visits them: per eliminated
  /// block e, elim_terms_[elim_first_[e], elim_first_[e + 1]); per term its rows, the offset of
  /// its eliminated block's Jacobian and its other free blocks elim_others_[first, first + count).
  struct ElimTerm {
    int rows = 0;
    int jd_offset = 0;
    int first = 0;
    int count = 0;
  };
  struct ElimOther {
    int block = 0;
    int jac_offset = 0;
  };
  std::vector<int> elim_first_;
  std::vector<ElimTerm> elim_terms_;
  std::vector<ElimOther> elim_others_;
  std::vector<const TangentJacobianSource*> tangent_source_;  ///< per residual, or null
  /// Residuals given by their normal equations (NormalEquationSource): per residual an index
  /// into dense_ (-1: given by rows).
  std::vector<int> dense_of_;
  struct DenseTerm {
    int residual = 0;
    const NormalEquationSource* source = nullptr;
    std::vector<int> local_offset;  ///< per block slot: its first column in H
    Eigen::MatrixXd H;               ///< J^T J (scaled after a scaled linearization)
    Eigen::VectorXd g;               ///< J^T r (likewise)
  };
  std::vector<DenseTerm> dense_;
  std::vector<double> x_, candidate_;
  std::vector<double> res_, jac_;
  std::vector<double> scale_;  ///< per column (states, then eliminated): Jacobi scaling
  Eigen::VectorXd gradient_;   ///< J^T r of the last linearization (scaled)
  double cost_ = 0.0;
  // Scratch.
  std::vector<const double*> params_;
  std::vector<double*> jac_ptrs_;
  std::vector<double> ambient_, plus_jac_, r_tmp_;
  std::vector<int> plus_jac_off_;
};

/// @brief Solves @p problem with Ceres (Dense Schur over the eliminated blocks) with @p options;
/// the reference the own solver is checked against, and the solver of
/// WindowSolverKind::kCeres.
ceres::Solver::Summary solveWithCeres(const WindowProblem& problem,
                                      ceres::Solver::Options options);

}  // namespace vins::estimator

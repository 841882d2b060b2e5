#include "vins/estimator/marginalization.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <utility>

#include "vins/estimator/pose_manifold.h"
#include "vins/estimator/solver_terms.h"

namespace vins::estimator {

namespace {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// H.block(r, c) += A^T B for the column-major m x a and m x b Jacobians, with fixed sizes for
/// the factors' common shapes (visual 2 x {6, 1}, IMU 15 x {6, 9}): Eigen's dynamic-size lazy
/// product is several times slower at these sizes.
template <int M, int A, int B>
bool addAtBFixed(const Eigen::MatrixXd& Ja, const Eigen::MatrixXd& Jb, Eigen::MatrixXd* H, int r,
                 int c) {
  if (Ja.rows() != M || Ja.cols() != A || Jb.cols() != B) return false;
  H->block<A, B>(r, c).noalias() += Eigen::Map<const Eigen::Matrix<double, M, A>>(Ja.data()).transpose() *
                                    Eigen::Map<const Eigen::Matrix<double, M, B>>(Jb.data());
  return true;
}

void addAtB(const Eigen::MatrixXd& Ja, const Eigen::MatrixXd& Jb, Eigen::MatrixXd* H, int r, int c) {
  if (addAtBFixed<2, 6, 6>(Ja, Jb, H, r, c) || addAtBFixed<2, 6, 1>(Ja, Jb, H, r, c) ||
      addAtBFixed<2, 1, 6>(Ja, Jb, H, r, c) || addAtBFixed<2, 1, 1>(Ja, Jb, H, r, c) ||
      addAtBFixed<15, 6, 6>(Ja, Jb, H, r, c) || addAtBFixed<15, 6, 9>(Ja, Jb, H, r, c) ||
      addAtBFixed<15, 9, 6>(Ja, Jb, H, r, c) || addAtBFixed<15, 9, 9>(Ja, Jb, H, r, c)) {
    return;
  }
  H->block(r, c, Ja.cols(), Jb.cols()).noalias() += Ja.transpose() * Jb;
}

[[noreturn]] void evaluationFailed(std::size_t residual_block) {
  throw std::runtime_error("MarginalizationInfo::preMarginalize: residual block " +
                           std::to_string(residual_block) + " failed to evaluate");
}

int tangentSizeOf(BlockKind kind, int size) {
  return kind == BlockKind::kPose ? PoseManifold::kTangentSize : size;
}

/// Ceres' Corrector (see the file comment of marginalization.h), applied in place.
void robustify(const ceres::LossFunction& loss, Eigen::VectorXd* r,
               std::vector<Eigen::MatrixXd>* jacobians) {
  const double s = r->squaredNorm();
  double rho[3];
  loss.Evaluate(s, rho);
  if (!(rho[1] > 0.0)) {  // a loss that switches the term off here: no information
    r->setZero();
    for (Eigen::MatrixXd& J : *jacobians) J.setZero();
    return;
  }
  const double sqrt_rho1 = std::sqrt(rho[1]);
  double residual_scaling = sqrt_rho1;
  double alpha_sq_norm = 0.0;
  if (s > 0.0 && rho[2] > 0.0) {
    const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * s * rho[2] / rho[1]);
    residual_scaling = sqrt_rho1 / (1.0 - alpha);
    alpha_sq_norm = alpha / s;
  }
  // J <- sqrt_rho1 (J - (alpha_sq_norm r) (r^T J)), column by column in place: the products and
  // their rounding of the one-expression Eigen form, without its temporaries (this runs for
  // every visual term of the marginalized frame).
  const Eigen::VectorXd scaled_r = alpha_sq_norm * (*r);
  for (Eigen::MatrixXd& J : *jacobians) {
    for (Eigen::Index c = 0; c < J.cols(); ++c) {
      double dot = 0.0;
      for (Eigen::Index i = 0; i < J.rows(); ++i) dot += (*r)[i] * J(i, c);
      for (Eigen::Index i = 0; i < J.rows(); ++i) {
        J(i, c) = sqrt_rho1 * (J(i, c) - scaled_r[i] * dot);
      }
    }
  }
  *r *= residual_scaling;
}

/// V diag(f(lambda)) V^T of a symmetric matrix, with f(lambda) = 1/lambda above the threshold and 0
/// otherwise.
Eigen::MatrixXd pseudoInverse(const Eigen::MatrixXd& A, double threshold) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (A + A.transpose()));
  const Eigen::VectorXd inv =
      (eig.eigenvalues().array() > threshold).select(eig.eigenvalues().array().inverse(), 0.0);
  return eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

int MarginalizationPrior::tangentSize() const {
  int n = 0;
  for (const int s : tangent_sizes) n += s;
  return n;
}

std::vector<int> MarginalizationPrior::indicesOf(
    const std::vector<const double*>& addresses) const {
  std::vector<int> indices;
  for (size_t k = 0; k < parameter_blocks.size(); ++k) {
    for (const double* a : addresses) {
      if (parameter_blocks[k] == a) {
        indices.push_back(static_cast<int>(k));
        break;
      }
    }
  }
  return indices;
}

MarginalizationPrior MarginalizationPrior::withShiftedAddresses(
    const std::unordered_map<const double*, double*>& new_address) const {
  MarginalizationPrior shifted = *this;
  for (size_t k = 0; k < parameter_blocks.size(); ++k) {
    const auto it = new_address.find(parameter_blocks[k]);
    if (it == new_address.end()) {
      throw std::invalid_argument("MarginalizationPrior::withShiftedAddresses: kept block " +
                                  std::to_string(k) + " (size " + std::to_string(block_sizes[k]) +
                                  ") has no new address");
    }
    shifted.parameter_blocks[k] = it->second;
  }
  return shifted;
}

bool MarginalizationPrior::delta(double const* const* values, Eigen::VectorXd* dx) const {
  dx->resize(tangentSize());
  const PoseManifold manifold;
  for (size_t k = 0; k < parameter_blocks.size(); ++k) {
    const Eigen::VectorXd& x0 = linearization_points[k];
    if (kinds[k] == BlockKind::kPose) {
      if (!manifold.Minus(values[k], x0.data(), dx->data() + tangent_offsets[k])) return false;
    } else {
      dx->segment(tangent_offsets[k], block_sizes[k]) =
          Eigen::Map<const Eigen::VectorXd>(values[k], block_sizes[k]) - x0;
    }
  }
  return true;
}

double MarginalizationPrior::cost() const {
  std::vector<const double*> values(parameter_blocks.begin(), parameter_blocks.end());
  Eigen::VectorXd dx;
  if (!delta(values.data(), &dx)) return std::numeric_limits<double>::infinity();
  return 0.5 * (r + J * dx).squaredNorm();
}

void MarginalizationInfo::addResidualBlock(ResidualBlockInfo info) {
  if (!info.cost_function) {
    throw std::invalid_argument("MarginalizationInfo::addResidualBlock: null cost function");
  }
  const std::vector<int32_t>& sizes = info.cost_function->parameter_block_sizes();
  if (sizes.size() != info.parameter_blocks.size()) {
    throw std::invalid_argument("MarginalizationInfo::addResidualBlock: the cost function has " +
                                std::to_string(sizes.size()) + " parameter blocks, " +
                                std::to_string(info.parameter_blocks.size()) + " given");
  }
  for (size_t k = 0; k < sizes.size(); ++k) {
    const double* block = info.parameter_blocks[k];
    if (block == nullptr) {
      throw std::invalid_argument("MarginalizationInfo::addResidualBlock: null parameter block");
    }
    const auto it = block_size_.find(block);
    if (it != block_size_.end() && it->second != sizes[k]) {
      throw std::invalid_argument(
          "MarginalizationInfo::addResidualBlock: a parameter block appears with sizes " +
          std::to_string(it->second) + " and " + std::to_string(sizes[k]));
    }
  }
  for (const int d : info.drop_set) {
    if (d < 0 || d >= static_cast<int>(sizes.size())) {
      throw std::invalid_argument("MarginalizationInfo::addResidualBlock: drop index " +
                                  std::to_string(d) + " out of range");
    }
  }
  for (size_t k = 0; k < sizes.size(); ++k) {
    if (block_size_.emplace(info.parameter_blocks[k], sizes[k]).second) {
      order_.push_back(info.parameter_blocks[k]);
    }
  }
  blocks_.push_back(std::move(info));
  linearized_ = false;
}

void MarginalizationInfo::addResidualBlock(std::shared_ptr<const ceres::CostFunction> cost_function,
                                           std::shared_ptr<const ceres::LossFunction> loss_function,
                                           std::vector<double*> parameter_blocks,
                                           std::vector<int> drop_set) {
  addResidualBlock(ResidualBlockInfo{std::move(cost_function), std::move(loss_function),
                                     std::move(parameter_blocks), std::move(drop_set)});
}

void MarginalizationInfo::setBlockKind(const double* block, BlockKind kind) {
  kind_override_[block] = kind;
  linearized_ = false;
}

BlockKind MarginalizationInfo::kindOf(const double* block, int size) const {
  const auto it = kind_override_.find(block);
  if (it != kind_override_.end()) return it->second;
  return size == PoseManifold::kAmbientSize ? BlockKind::kPose : BlockKind::kEuclidean;
}

void MarginalizationInfo::preMarginalize() {
  evaluated_.clear();
  evaluated_.reserve(blocks_.size());
  x0_.clear();
  for (const double* block : order_) {
    const int size = block_size_.at(block);
    if (kindOf(block, size) == BlockKind::kPose && size != PoseManifold::kAmbientSize) {
      throw std::invalid_argument("MarginalizationInfo: a pose block must have size 7");
    }
    x0_[block] = Eigen::Map<const Eigen::VectorXd>(block, size);
  }
  const PoseManifold manifold;
  // The ambient Jacobians' buffers, reused from one residual block to the next.
  std::vector<RowMajorMatrix> ambient;
  std::vector<double*> jacobian_ptrs;
  for (size_t b = 0; b < blocks_.size(); ++b) {
    const ResidualBlockInfo& info = blocks_[b];
    const std::vector<int32_t>& sizes = info.cost_function->parameter_block_sizes();
    const int num_residuals = info.cost_function->num_residuals();
    Evaluated e;
    // The factor's tangent faces (solver_terms.h) hold for the VINS pose convention: usable when
    // every 7-block here is a pose and every pose a 7-block.
    bool vins_kinds = true;
    for (size_t k = 0; k < sizes.size(); ++k) {
      const bool pose = kindOf(info.parameter_blocks[k], sizes[k]) == BlockKind::kPose;
      vins_kinds = vins_kinds && pose == (sizes[k] == PoseManifold::kAmbientSize);
    }
    const auto* normal = vins_kinds && !info.loss_function
                             ? dynamic_cast<const NormalEquationSource*>(info.cost_function.get())
                             : nullptr;
    if (normal != nullptr) {
      double cost = 0.0;
      if (!normal->normalEquations(info.parameter_blocks.data(), &e.JtJ, &e.Jtr, &cost)) {
        evaluationFailed(b);
      }
      e.dense = true;
      int local = 0;
      for (size_t k = 0; k < sizes.size(); ++k) {
        e.local_offset.push_back(local);
        local += tangentSizeOf(kindOf(info.parameter_blocks[k], sizes[k]), sizes[k]);
      }
      evaluated_.push_back(std::move(e));
      continue;
    }
    const auto* direct =
        vins_kinds ? dynamic_cast<const TangentJacobianSource*>(info.cost_function.get()) : nullptr;
    e.residual.resize(num_residuals);
    if (direct != nullptr) {
      std::vector<RowMajorMatrix> tangent(sizes.size());
      jacobian_ptrs.resize(sizes.size());
      for (size_t k = 0; k < sizes.size(); ++k) {
        tangent[k].resize(num_residuals,
                          tangentSizeOf(kindOf(info.parameter_blocks[k], sizes[k]), sizes[k]));
        jacobian_ptrs[k] = tangent[k].data();
      }
      if (!direct->evaluateWithTangentJacobians(info.parameter_blocks.data(), e.residual.data(),
                                                jacobian_ptrs.data())) {
        evaluationFailed(b);
      }
      e.tangent_jacobians.resize(sizes.size());
      for (size_t k = 0; k < sizes.size(); ++k) e.tangent_jacobians[k] = tangent[k];
      if (info.loss_function) robustify(*info.loss_function, &e.residual, &e.tangent_jacobians);
      evaluated_.push_back(std::move(e));
      continue;
    }
    if (ambient.size() < sizes.size()) ambient.resize(sizes.size());
    jacobian_ptrs.resize(sizes.size());
    for (size_t k = 0; k < sizes.size(); ++k) {
      ambient[k].resize(num_residuals, sizes[k]);
      jacobian_ptrs[k] = ambient[k].data();
    }
    if (!info.cost_function->Evaluate(info.parameter_blocks.data(), e.residual.data(),
                                      jacobian_ptrs.data())) {
      evaluationFailed(b);
    }
    e.tangent_jacobians.resize(sizes.size());
    for (size_t k = 0; k < sizes.size(); ++k) {
      const double* block = info.parameter_blocks[k];
      if (kindOf(block, sizes[k]) == BlockKind::kPose) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus;
        manifold.PlusJacobian(block, plus.data());
        e.tangent_jacobians[k] = ambient[k] * plus;
      } else {
        e.tangent_jacobians[k] = ambient[k];
      }
    }
    if (info.loss_function) robustify(*info.loss_function, &e.residual, &e.tangent_jacobians);
    evaluated_.push_back(std::move(e));
  }
  linearized_ = true;
}

MarginalizationPrior MarginalizationInfo::marginalize() const {
  if (!linearized_) {
    throw std::logic_error("MarginalizationInfo::marginalize: call preMarginalize() first");
  }
  std::unordered_set<const double*> dropped;
  for (const ResidualBlockInfo& info : blocks_) {
    for (const int d : info.drop_set) dropped.insert(info.parameter_blocks[d]);
  }
  // Dropped scalar blocks that share no residual block with another dropped scalar (the inverse
  // depths of the features anchored in the dropped frame): their part of H_mm is diagonal and is
  // eliminated first, in closed form.
  std::unordered_set<const double*> diagonal;
  for (const double* block : dropped) {
    if (tangentSizeOf(kindOf(block, block_size_.at(block)), block_size_.at(block)) == 1) {
      diagonal.insert(block);
    }
  }
  for (const ResidualBlockInfo& info : blocks_) {
    int scalars = 0;
    for (const double* block : info.parameter_blocks) scalars += diagonal.count(block) ? 1 : 0;
    if (scalars < 2) continue;
    for (const double* block : info.parameter_blocks) diagonal.erase(block);
  }
  // Tangent offsets: dropped blocks first (eq. 61: the coupled ones, then the diagonal scalars),
  // then the kept ones, each in order of first appearance.
  std::unordered_map<const double*, int> offset;
  int m = 0;
  for (const double* block : order_) {
    if (dropped.count(block) == 0 || diagonal.count(block) != 0) continue;
    offset[block] = m;
    m += tangentSizeOf(kindOf(block, block_size_.at(block)), block_size_.at(block));
  }
  const int m1 = m;  // coupled dropped part
  for (const double* block : order_) {
    if (diagonal.count(block) == 0) continue;
    offset[block] = m++;
  }
  const int m2 = m - m1;  // diagonal dropped part
  int total = m;
  MarginalizationPrior prior;
  for (const double* block : order_) {
    if (dropped.count(block) != 0) continue;
    const int size = block_size_.at(block);
    const BlockKind kind = kindOf(block, size);
    offset[block] = total;
    prior.parameter_blocks.push_back(const_cast<double*>(block));
    prior.block_sizes.push_back(size);
    prior.tangent_sizes.push_back(tangentSizeOf(kind, size));
    prior.tangent_offsets.push_back(total - m);
    prior.kinds.push_back(kind);
    prior.linearization_points.push_back(x0_.at(block));
    total += tangentSizeOf(kind, size);
  }
  const int n = total - m;

  // H = sum J^T J, b = -sum J^T r (eq. 43); the upper triangle is accumulated, then mirrored.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(total, total);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(total);
  std::vector<int> block_offset;  // of the residual block's parameter blocks, looked up once
  for (size_t i = 0; i < blocks_.size(); ++i) {
    const ResidualBlockInfo& info = blocks_[i];
    const Evaluated& e = evaluated_[i];
    block_offset.resize(info.parameter_blocks.size());
    for (size_t k = 0; k < info.parameter_blocks.size(); ++k) {
      block_offset[k] = offset.at(info.parameter_blocks[k]);
    }
    if (e.dense) {
      // Block k's columns in e.JtJ: from its local offset to the next block's (or the end).
      const auto tangentOf = [&e](size_t k) {
        return static_cast<int>(
            (k + 1 < e.local_offset.size() ? e.local_offset[k + 1] : e.Jtr.size()) -
            e.local_offset[k]);
      };
      for (size_t k = 0; k < info.parameter_blocks.size(); ++k) {
        const int ok = block_offset[k];
        const int tk = tangentOf(k);
        b.segment(ok, tk) -= e.Jtr.segment(e.local_offset[k], tk);
        for (size_t l = 0; l < info.parameter_blocks.size(); ++l) {
          const int ol = block_offset[l];
          if (ol < ok) continue;
          const int tl = tangentOf(l);
          H.block(ok, ol, tk, tl) += e.JtJ.block(e.local_offset[k], e.local_offset[l], tk, tl);
        }
      }
      continue;
    }
    for (size_t k = 0; k < info.parameter_blocks.size(); ++k) {
      const Eigen::MatrixXd& Jk = e.tangent_jacobians[k];
      const int ok = block_offset[k];
      b.segment(ok, Jk.cols()).noalias() -= Jk.transpose() * e.residual;
      for (size_t l = 0; l < info.parameter_blocks.size(); ++l) {
        const int ol = block_offset[l];
        if (ol < ok) continue;
        addAtB(Jk, e.tangent_jacobians[l], &H, ok, ol);
      }
    }
  }
  H.triangularView<Eigen::StrictlyLower>() = H.transpose().eval();

  // Schur complement (eq. 62) with a pseudo-inverse of H_mm, in two steps that give the same
  // result: the diagonal scalars (1/h, or 0 at or below the threshold), then the coupled part by
  // a thresholded eigen-decomposition of what remains of it.
  Eigen::MatrixXd H_star;
  Eigen::VectorXd b_star;
  if (m > 0) {
    const int rest = m1 + n;  // coupled dropped part, then the kept part
    Eigen::MatrixXd R(rest, rest);
    Eigen::VectorXd b_rest(rest);
    R.topLeftCorner(m1, m1) = H.topLeftCorner(m1, m1);
    R.topRightCorner(m1, n) = H.topRightCorner(m1, n);
    R.bottomLeftCorner(n, m1) = H.bottomLeftCorner(n, m1);
    R.bottomRightCorner(n, n) = H.bottomRightCorner(n, n);
    b_rest << b.head(m1), b.tail(n);
    if (m2 > 0) {
      Eigen::VectorXd d_inv(m2);
      for (int k = 0; k < m2; ++k) {
        const double h = H(m1 + k, m1 + k);
        d_inv[k] = h > options_.drop_eigenvalue_threshold ? 1.0 / h : 0.0;
      }
      Eigen::MatrixXd C(rest, m2);  // coupling of the rest with the diagonal scalars
      C.topRows(m1) = H.block(0, m1, m1, m2);
      C.bottomRows(n) = H.block(m, m1, n, m2);
      const Eigen::MatrixXd C_d_inv = C * d_inv.asDiagonal();
      R.noalias() -= C_d_inv * C.transpose();
      b_rest.noalias() -= C_d_inv * b.segment(m1, m2);
    }
    if (m1 > 0) {
      const Eigen::MatrixXd A_inv =
          pseudoInverse(R.topLeftCorner(m1, m1), options_.drop_eigenvalue_threshold);
      const Eigen::MatrixXd H_rm_A_inv = R.bottomLeftCorner(n, m1) * A_inv;
      H_star = R.bottomRightCorner(n, n);
      H_star.noalias() -= H_rm_A_inv * R.topRightCorner(m1, n);
      b_star = b_rest.tail(n);
      b_star.noalias() -= H_rm_A_inv * b_rest.head(m1);
    } else {
      H_star = R;
      b_star = b_rest;
    }
  } else {
    H_star = H;
    b_star = b;
  }

  // H* = P^T L D L^T P = J*^T J* with J* = D^(1/2) L^T P, and r* = -D^(-1/2) L^-1 P b* so that
  // J*^T r* = -b* (LDLT with pivoting: the semi-definite H* is fine, its null directions end up
  // as the trailing pivots, which are dropped at or below prior_eigenvalue_threshold as the
  // original drops eigenvalues; 20-30 times cheaper than the eigen-decomposition at n = 157).
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(0.5 * (H_star + H_star.transpose()));
  const Eigen::VectorXd& D = ldlt.vectorD();
  const Eigen::MatrixXd L = ldlt.matrixL();
  const Eigen::MatrixXd P = ldlt.transpositionsP() * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd Lt_P = L.transpose() * P;
  Eigen::VectorXd y = ldlt.transpositionsP() * b_star;
  L.triangularView<Eigen::UnitLower>().solveInPlace(y);  // L^-1 P b*
  std::vector<int> rows;
  for (int k = 0; k < n; ++k) {
    if (D[k] > options_.prior_eigenvalue_threshold) rows.push_back(k);
  }
  const int rank = static_cast<int>(rows.size());
  prior.J.resize(rank, n);
  prior.r.resize(rank);
  for (int i = 0; i < rank; ++i) {
    const double sqrt_d = std::sqrt(D[rows[i]]);
    prior.J.row(i) = sqrt_d * Lt_P.row(rows[i]);
    prior.r[i] = -y[rows[i]] / sqrt_d;
  }
  // J*^T J* for the window solver: H* = sum_k D_k (L^T P)_k^T (L^T P)_k over all pivots, less
  // the dropped pivots' terms (a few, the window's unobservable directions).
  prior.JtJ = 0.5 * (H_star + H_star.transpose());
  for (int k = 0, next = 0; k < n; ++k) {
    if (next < rank && rows[static_cast<std::size_t>(next)] == k) {
      ++next;
      continue;
    }
    prior.JtJ.noalias() -= D[k] * Lt_P.row(k).transpose() * Lt_P.row(k);
  }
  return prior;
}

}  // namespace vins::estimator

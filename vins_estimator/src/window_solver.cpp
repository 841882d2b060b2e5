#include "vins/estimator/window_solver.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

namespace vins::estimator {

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstRowMap = Eigen::Map<const RowMajor>;
using RowMap = Eigen::Map<RowMajor>;

/// Triggs' correction of a robustified residual block (Triggs et al., "Bundle adjustment: a
/// modern synthesis", section 4.3; the scheme Ceres documents for its loss functions): with
/// s = |r|^2 and rho', rho'' of the loss at s, alpha solves alpha^2 / 2 - alpha - s rho'' / rho' = 0,
/// r <- sqrt(rho') / (1 - alpha) r and J <- sqrt(rho') (I - alpha r r^T / s) J, so that the
/// Gauss-Newton model of the corrected block has the gradient and (to first order) the curvature
/// of rho(|r|^2) / 2. Returns the cost 0.5 rho(s).
double robustify(const ceres::LossFunction* loss, int m, double* r, double* const* jacobians,
                 const int* cols, int count) {
  Eigen::Map<Eigen::VectorXd> res(r, m);
  const double s = res.squaredNorm();
  if (loss == nullptr) return 0.5 * s;
  double rho[3];
  loss->Evaluate(s, rho);
  const double sqrt_rho1 = std::sqrt(std::max(rho[1], 0.0));
  double residual_scale = sqrt_rho1;
  double alpha_over_s = 0.0;
  if (s > 0.0 && rho[2] > 0.0 && rho[1] > 0.0) {
    const double d = 1.0 + 2.0 * s * rho[2] / rho[1];
    const double alpha = 1.0 - std::sqrt(d);
    residual_scale = sqrt_rho1 / (1.0 - alpha);
    alpha_over_s = alpha / s;
  }
  for (int k = 0; k < count; ++k) {
    if (jacobians[k] == nullptr) continue;
    RowMap J(jacobians[k], m, cols[k]);
    if (alpha_over_s != 0.0) {
      const Eigen::RowVectorXd rT_J = res.transpose() * J;
      J -= alpha_over_s * res * rT_J;
    }
    J *= sqrt_rho1;
  }
  res *= residual_scale;
  return 0.5 * rho[0];
}

/// H.block(ra, ca) += A^T B for row-major m x a and m x b blocks (fixed sizes for the factors'
/// common shapes: visual 2 x {6, 1}, IMU 15 x {6, 9}).
template <int M, int A, int B>
void addAtBFixed(const double* a, const double* b, int m, Eigen::MatrixXd* H, int ra, int ca) {
  using MA = Eigen::Matrix<double, M, A, (A == 1 ? Eigen::ColMajor : Eigen::RowMajor)>;
  using MB = Eigen::Matrix<double, M, B, (B == 1 ? Eigen::ColMajor : Eigen::RowMajor)>;
  (void)m;
  const Eigen::Map<const MA> Ja(a);
  const Eigen::Map<const MB> Jb(b);
  H->block<A, B>(ra, ca).noalias() += Ja.transpose() * Jb;
}

/// out += J s (kTranspose false: out has m rows, s t) or J^T s (true: out t, s m), for a
/// row-major m x t J, with fixed sizes for the factors' common shapes.
template <bool kTranspose, int M, int T>
void addProductFixed(const double* J, const double* s, double* out) {
  using MJ = Eigen::Matrix<double, M, T, (T == 1 ? Eigen::ColMajor : Eigen::RowMajor)>;
  const Eigen::Map<const MJ> Jm(J);
  if constexpr (kTranspose) {
    Eigen::Map<Eigen::Matrix<double, T, 1>>{out}.noalias() +=
        Jm.transpose() * Eigen::Map<const Eigen::Matrix<double, M, 1>>(s);
  } else {
    Eigen::Map<Eigen::Matrix<double, M, 1>>{out}.noalias() +=
        Jm * Eigen::Map<const Eigen::Matrix<double, T, 1>>(s);
  }
}

template <bool kTranspose>
void addProduct(const double* J, int m, int t, const double* s, double* out) {
  if (m == 2 && t == 6) return addProductFixed<kTranspose, 2, 6>(J, s, out);
  if (m == 2 && t == 1) return addProductFixed<kTranspose, 2, 1>(J, s, out);
  if (m == 15 && t == 6) return addProductFixed<kTranspose, 15, 6>(J, s, out);
  if (m == 15 && t == 9) return addProductFixed<kTranspose, 15, 9>(J, s, out);
  if constexpr (kTranspose) {
    Eigen::Map<Eigen::VectorXd>{out, t}.noalias() +=
        ConstRowMap(J, m, t).transpose() * Eigen::Map<const Eigen::VectorXd>(s, m);
  } else {
    Eigen::Map<Eigen::VectorXd>{out, m}.noalias() +=
        ConstRowMap(J, m, t) * Eigen::Map<const Eigen::VectorXd>(s, t);
  }
}

/// out (m) += J s (t).
void addJs(const double* J, int m, int t, const double* s, double* out) {
  addProduct<false>(J, m, t, s, out);
}

/// out (t) += J^T v (m).
void addJtv(const double* J, int m, int t, const double* v, double* out) {
  addProduct<true>(J, m, t, v, out);
}

void addAtB(const double* a, int ta, const double* b, int tb, int m, Eigen::MatrixXd* H, int ra,
            int ca) {
  if (m == 2) {
    if (ta == 6 && tb == 6) return addAtBFixed<2, 6, 6>(a, b, m, H, ra, ca);
    if (ta == 1 && tb == 6) return addAtBFixed<2, 1, 6>(a, b, m, H, ra, ca);
    if (ta == 6 && tb == 1) return addAtBFixed<2, 6, 1>(a, b, m, H, ra, ca);
  } else if (m == 15) {
    if (ta == 6 && tb == 6) return addAtBFixed<15, 6, 6>(a, b, m, H, ra, ca);
    if (ta == 6 && tb == 9) return addAtBFixed<15, 6, 9>(a, b, m, H, ra, ca);
    if (ta == 9 && tb == 6) return addAtBFixed<15, 9, 6>(a, b, m, H, ra, ca);
    if (ta == 9 && tb == 9) return addAtBFixed<15, 9, 9>(a, b, m, H, ra, ca);
  }
  H->block(ra, ca, ta, tb).noalias() += ConstRowMap(a, m, ta).transpose() * ConstRowMap(b, m, tb);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// WindowProblem

int WindowProblem::add(double* values, int size, const ceres::Manifold* manifold, bool eliminated) {
  if (values == nullptr || size <= 0) throw std::invalid_argument("WindowProblem: empty block");
  if (index_.count(values) != 0) throw std::invalid_argument("WindowProblem: block added twice");
  Block b;
  b.values = values;
  b.size = size;
  b.manifold = manifold;
  b.tangent_size = manifold != nullptr ? manifold->TangentSize() : size;
  b.eliminated = eliminated;
  if (manifold != nullptr && manifold->AmbientSize() != size) {
    throw std::invalid_argument("WindowProblem: manifold size differs from the block's");
  }
  blocks_.push_back(b);
  const int id = static_cast<int>(blocks_.size()) - 1;
  index_[values] = id;
  return id;
}

void WindowProblem::addStateBlock(double* values, int size, const ceres::Manifold* manifold) {
  add(values, size, manifold, false);
}

void WindowProblem::addEliminatedBlock(double* value) { add(value, 1, nullptr, true); }

void WindowProblem::setConstant(double* values) {
  const auto it = index_.find(values);
  if (it == index_.end()) throw std::invalid_argument("WindowProblem: constant block not added");
  blocks_[static_cast<std::size_t>(it->second)].constant = true;
}

void WindowProblem::addResidualBlock(const ceres::CostFunction* cost,
                                     const ceres::LossFunction* loss,
                                     const std::vector<double*>& blocks) {
  if (cost == nullptr) throw std::invalid_argument("WindowProblem: null cost function");
  const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
  if (sizes.size() != blocks.size()) {
    throw std::invalid_argument("WindowProblem: " + std::to_string(blocks.size()) +
                                " blocks for a cost function of " + std::to_string(sizes.size()));
  }
  Residual r;
  r.cost = cost;
  r.loss = loss;
  r.first = static_cast<int>(block_ids_.size());
  r.count = static_cast<int>(blocks.size());
  int eliminated = 0;
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    const auto it = index_.find(blocks[k]);
    if (it == index_.end()) throw std::invalid_argument("WindowProblem: residual on an unknown block");
    const Block& b = blocks_[static_cast<std::size_t>(it->second)];
    if (b.size != sizes[k]) throw std::invalid_argument("WindowProblem: block size mismatch");
    if (b.eliminated) ++eliminated;
    block_ids_.push_back(it->second);
  }
  if (eliminated > 1) {
    block_ids_.resize(static_cast<std::size_t>(r.first));
    throw std::invalid_argument("WindowProblem: a residual block holds two eliminated blocks");
  }
  residuals_.push_back(r);
}

bool WindowProblem::evaluateResidual(int i, double* residuals) const {
  const Residual& r = residuals_.at(static_cast<std::size_t>(i));
  std::vector<const double*> params;
  for (int k = 0; k < r.count; ++k) {
    params.push_back(blocks_[static_cast<std::size_t>(block_ids_[static_cast<std::size_t>(r.first + k)])].values);
  }
  return r.cost->Evaluate(params.data(), residuals, nullptr);
}

// ---------------------------------------------------------------------------------------------
// WindowSolver: layout

WindowSolver::WindowSolver(const WindowProblem& problem) : problem_(problem) {
  const auto& blocks = problem_.blocks();
  const auto& residuals = problem_.residuals();
  const auto& ids = problem_.blockIds();
  offset_.resize(blocks.size());
  col_.assign(blocks.size(), -1);
  plus_jac_off_.assign(blocks.size(), -1);
  int values = 0;
  int plus = 0;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    offset_[b] = values;
    values += blocks[b].size;
    if (blocks[b].constant) continue;
    if (blocks[b].eliminated) {
      ++num_elim_;
    } else {
      col_[b] = num_cols_;
      num_cols_ += blocks[b].tangent_size;
      if (blocks[b].manifold != nullptr) {
        plus_jac_off_[b] = plus;
        plus += blocks[b].size * blocks[b].tangent_size;
      }
    }
  }
  int e = 0;
  std::vector<int> elim_index(blocks.size(), -1);
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    if (!blocks[b].constant && blocks[b].eliminated) {
      elim_index[b] = e;
      col_[b] = num_cols_ + e++;
    }
  }
  x_.resize(static_cast<std::size_t>(values));
  plus_jac_.resize(static_cast<std::size_t>(plus));
  res_off_.resize(residuals.size());
  jac_off_.assign(ids.size(), -1);
  elim_slot_.assign(residuals.size(), -1);
  elim_residuals_.resize(static_cast<std::size_t>(num_elim_));
  int res = 0;
  int jac = 0;
  std::size_t max_params = 0;
  std::size_t max_ambient = 0;
  std::size_t max_rows = 0;
  tangent_source_.assign(residuals.size(), nullptr);
  dense_of_.assign(residuals.size(), -1);
  for (std::size_t ri = 0; ri < residuals.size(); ++ri) {
    const WindowProblem::Residual& r = residuals[ri];
    const int m = r.cost->num_residuals();
    res_off_[ri] = res;
    res += m;
    max_params = std::max(max_params, static_cast<std::size_t>(r.count));
    max_rows = std::max(max_rows, static_cast<std::size_t>(m));
    const auto* normal =
        r.loss == nullptr ? dynamic_cast<const NormalEquationSource*>(r.cost) : nullptr;
    bool holds_eliminated = false;
    for (int k = 0; k < r.count; ++k) {
      holds_eliminated = holds_eliminated ||
                         blocks[static_cast<std::size_t>(ids[static_cast<std::size_t>(r.first + k)])]
                             .eliminated;
    }
    if (normal != nullptr && !holds_eliminated) {
      DenseTerm d;
      d.residual = static_cast<int>(ri);
      d.source = normal;
      int local = 0;
      for (int k = 0; k < r.count; ++k) {
        d.local_offset.push_back(local);
        local += blocks[static_cast<std::size_t>(ids[static_cast<std::size_t>(r.first + k)])]
                     .tangent_size;
      }
      dense_of_[ri] = static_cast<int>(dense_.size());
      dense_.push_back(std::move(d));
      continue;
    }
    tangent_source_[ri] = dynamic_cast<const TangentJacobianSource*>(r.cost);
    std::size_t ambient = 0;
    for (int k = 0; k < r.count; ++k) {
      const std::size_t slot = static_cast<std::size_t>(r.first + k);
      const int b = ids[slot];
      const WindowProblem::Block& block = blocks[static_cast<std::size_t>(b)];
      if (block.constant) continue;
      jac_off_[slot] = jac;
      jac += m * block.tangent_size;
      ambient += static_cast<std::size_t>(m * block.size);
      if (block.eliminated) {
        elim_slot_[ri] = k;
        elim_residuals_[static_cast<std::size_t>(elim_index[static_cast<std::size_t>(b)])].push_back(
            static_cast<int>(ri));
      }
    }
    max_ambient = std::max(max_ambient, ambient);
  }
  res_.resize(static_cast<std::size_t>(res));
  jac_.resize(static_cast<std::size_t>(jac));
  elim_first_.push_back(0);
  for (const std::vector<int>& terms : elim_residuals_) {
    for (const int ri : terms) {
      const WindowProblem::Residual& r = residuals[static_cast<std::size_t>(ri)];
      const int ke = elim_slot_[static_cast<std::size_t>(ri)];
      ElimTerm t;
      t.rows = r.cost->num_residuals();
      t.jd_offset = jac_off_[static_cast<std::size_t>(r.first + ke)];
      t.first = static_cast<int>(elim_others_.size());
      for (int k = 0; k < r.count; ++k) {
        const std::size_t slot = static_cast<std::size_t>(r.first + k);
        if (k == ke || jac_off_[slot] < 0) continue;
        elim_others_.push_back({ids[slot], jac_off_[slot]});
      }
      t.count = static_cast<int>(elim_others_.size()) - t.first;
      elim_terms_.push_back(t);
    }
    elim_first_.push_back(static_cast<int>(elim_terms_.size()));
  }
  params_.resize(max_params);
  jac_ptrs_.resize(max_params);
  ambient_.resize(max_ambient);
  r_tmp_.resize(max_rows);
  scale_.assign(static_cast<std::size_t>(num_cols_ + num_elim_), 1.0);
}

int WindowSolver::stateColumn(const double* values) const {
  const auto& blocks = problem_.blocks();
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    if (blocks[b].values == values) return blocks[b].eliminated ? -1 : col_[b];
  }
  return -1;
}

const double* const* WindowSolver::parameterPointers(int residual, const std::vector<double>& x) {
  const WindowProblem::Residual& r = problem_.residuals()[static_cast<std::size_t>(residual)];
  const auto& ids = problem_.blockIds();
  for (int k = 0; k < r.count; ++k) {
    params_[static_cast<std::size_t>(k)] =
        x.data() + offset_[static_cast<std::size_t>(ids[static_cast<std::size_t>(r.first + k)])];
  }
  return params_.data();
}

// ---------------------------------------------------------------------------------------------
// WindowSolver: evaluation

template <class F>
void WindowSolver::forEachJacobian(F&& f) const {
  const auto& residuals = problem_.residuals();
  const auto& ids = problem_.blockIds();
  for (std::size_t ri = 0; ri < residuals.size(); ++ri) {
    const WindowProblem::Residual& r = residuals[ri];
    const int m = r.cost->num_residuals();
    for (int k = 0; k < r.count; ++k) {
      const std::size_t slot = static_cast<std::size_t>(r.first + k);
      if (jac_off_[slot] < 0) continue;
      const std::size_t b = static_cast<std::size_t>(ids[slot]);
      f(ri, m, b, problem_.blocks()[b].tangent_size, jac_off_[slot]);
    }
  }
}

template <class F>
void WindowSolver::forEachDenseBlock(F&& f) const {
  const auto& residuals = problem_.residuals();
  const auto& ids = problem_.blockIds();
  for (std::size_t d = 0; d < dense_.size(); ++d) {
    const WindowProblem::Residual& r = residuals[static_cast<std::size_t>(dense_[d].residual)];
    for (int k = 0; k < r.count; ++k) {
      const std::size_t b = static_cast<std::size_t>(ids[static_cast<std::size_t>(r.first + k)]);
      if (col_[b] < 0) continue;
      f(d, b, dense_[d].local_offset[static_cast<std::size_t>(k)]);
    }
  }
}

bool WindowSolver::evaluateCost(const std::vector<double>& x, double* cost) {
  const auto& residuals = problem_.residuals();
  double total = 0.0;
  for (std::size_t ri = 0; ri < residuals.size(); ++ri) {
    const WindowProblem::Residual& r = residuals[ri];
    const int m = r.cost->num_residuals();
    if (!r.cost->Evaluate(parameterPointers(static_cast<int>(ri), x), r_tmp_.data(), nullptr)) {
      return false;
    }
    const double s = Eigen::Map<const Eigen::VectorXd>(r_tmp_.data(), m).squaredNorm();
    if (!std::isfinite(s)) return false;
    if (r.loss == nullptr) {
      total += 0.5 * s;
    } else {
      double rho[3];
      r.loss->Evaluate(s, rho);
      total += 0.5 * rho[0];
    }
  }
  *cost = total;
  return std::isfinite(total);
}

bool WindowSolver::linearize(bool scale) {
  const auto& blocks = problem_.blocks();
  const auto& residuals = problem_.residuals();
  const auto& ids = problem_.blockIds();
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    if (plus_jac_off_[b] < 0) continue;
    blocks[b].manifold->PlusJacobian(x_.data() + offset_[b], plus_jac_.data() + plus_jac_off_[b]);
  }
  double total = 0.0;
  double* tangent[64];
  int tangent_cols[64];
  for (std::size_t ri = 0; ri < residuals.size(); ++ri) {
    const WindowProblem::Residual& r = residuals[ri];
    if (r.count > 64) throw std::length_error("WindowSolver: more than 64 blocks in a residual");
    const int m = r.cost->num_residuals();
    if (dense_of_[ri] >= 0) {
      DenseTerm& d = dense_[static_cast<std::size_t>(dense_of_[ri])];
      double c = 0.0;
      if (!d.source->normalEquations(parameterPointers(static_cast<int>(ri), x_), &d.H, &d.g, &c) ||
          !std::isfinite(c) || !d.H.allFinite() || !d.g.allFinite()) {
        return false;
      }
      total += c;
      continue;
    }
    const TangentJacobianSource* direct = tangent_source_[ri];
    std::size_t amb = 0;
    bool any = false;
    for (int k = 0; k < r.count; ++k) {
      const std::size_t slot = static_cast<std::size_t>(r.first + k);
      const WindowProblem::Block& block = blocks[static_cast<std::size_t>(ids[slot])];
      tangent[k] = nullptr;
      tangent_cols[k] = block.tangent_size;
      if (jac_off_[slot] < 0) {
        jac_ptrs_[static_cast<std::size_t>(k)] = nullptr;
        continue;
      }
      any = true;
      tangent[k] = jac_.data() + jac_off_[slot];
      // Euclidean blocks are written straight into place; manifold blocks go through the
      // ambient scratch and their Plus Jacobian.
      if (block.manifold == nullptr || direct != nullptr) {
        jac_ptrs_[static_cast<std::size_t>(k)] = tangent[k];
      } else {
        jac_ptrs_[static_cast<std::size_t>(k)] = ambient_.data() + amb;
        amb += static_cast<std::size_t>(m * block.size);
      }
    }
    double* res = res_.data() + res_off_[ri];
    const double* const* params = parameterPointers(static_cast<int>(ri), x_);
    double** jacobians = any ? jac_ptrs_.data() : nullptr;
    if (!(direct != nullptr ? direct->evaluateWithTangentJacobians(params, res, jacobians)
                            : r.cost->Evaluate(params, res, jacobians))) {
      return false;
    }
    for (int k = 0; k < r.count; ++k) {
      if (tangent[k] == nullptr) continue;
      const std::size_t slot = static_cast<std::size_t>(r.first + k);
      const int b = ids[slot];
      const WindowProblem::Block& block = blocks[static_cast<std::size_t>(b)];
      if (block.manifold != nullptr && direct == nullptr) {
        RowMap(tangent[k], m, block.tangent_size).noalias() =
            ConstRowMap(jac_ptrs_[static_cast<std::size_t>(k)], m, block.size) *
            ConstRowMap(plus_jac_.data() + plus_jac_off_[static_cast<std::size_t>(b)], block.size,
                        block.tangent_size);
      }
      if (!ConstRowMap(tangent[k], m, block.tangent_size).allFinite()) return false;
    }
    if (!Eigen::Map<const Eigen::VectorXd>(res, m).allFinite()) return false;
    total += robustify(r.loss, m, res, tangent, tangent_cols, r.count);
  }
  cost_ = total;
  if (!std::isfinite(cost_)) return false;

  // Jacobi scaling of the columns, 1 / (1 + |column|), as Ceres' default.
  std::fill(scale_.begin(), scale_.end(), 1.0);
  if (scale) {
    std::vector<double> norm_sq(scale_.size(), 0.0);
    forEachJacobian([&](std::size_t, int m, std::size_t b, int t, int off) {
      const ConstRowMap J(jac_.data() + off, m, t);
      for (int c = 0; c < t; ++c) norm_sq[static_cast<std::size_t>(col_[b] + c)] += J.col(c).squaredNorm();
    });
    forEachDenseBlock([&](std::size_t d, std::size_t b, int local) {
      for (int c = 0; c < blocks[b].tangent_size; ++c) {
        norm_sq[static_cast<std::size_t>(col_[b] + c)] += dense_[d].H(local + c, local + c);
      }
    });
    for (std::size_t c = 0; c < scale_.size(); ++c) scale_[c] = 1.0 / (1.0 + std::sqrt(norm_sq[c]));
    std::vector<Eigen::VectorXd> dense_scale(dense_.size());
    for (std::size_t d = 0; d < dense_.size(); ++d) dense_scale[d] = Eigen::VectorXd::Ones(dense_[d].g.size());
    forEachDenseBlock([&](std::size_t d, std::size_t b, int local) {
      for (int c = 0; c < blocks[b].tangent_size; ++c) {
        dense_scale[d][local + c] = scale_[static_cast<std::size_t>(col_[b] + c)];
      }
    });
    for (std::size_t d = 0; d < dense_.size(); ++d) {
      dense_[d].H = dense_scale[d].asDiagonal() * dense_[d].H * dense_scale[d].asDiagonal();
      dense_[d].g = dense_scale[d].cwiseProduct(dense_[d].g);
    }
    forEachJacobian([&](std::size_t, int m, std::size_t b, int t, int off) {
      RowMap J(jac_.data() + off, m, t);
      for (int c = 0; c < t; ++c) J.col(c) *= scale_[static_cast<std::size_t>(col_[b] + c)];
    });
  }

  gradient_ = Eigen::VectorXd::Zero(num_cols_ + num_elim_);
  forEachDenseBlock([&](std::size_t d, std::size_t b, int local) {
    gradient_.segment(col_[b], blocks[b].tangent_size) +=
        dense_[d].g.segment(local, blocks[b].tangent_size);
  });
  forEachJacobian([&](std::size_t ri, int m, std::size_t b, int t, int off) {
    addJtv(jac_.data() + off, m, t, res_.data() + res_off_[ri], gradient_.data() + col_[b]);
  });
  return true;
}

double WindowSolver::jacobianNormSq(const Eigen::VectorXd& s) const {
  const auto& blocks = problem_.blocks();
  const auto& residuals = problem_.residuals();
  const auto& ids = problem_.blockIds();
  double total = 0.0;
  for (const DenseTerm& d : dense_) {
    const WindowProblem::Residual& r = residuals[static_cast<std::size_t>(d.residual)];
    Eigen::VectorXd local = Eigen::VectorXd::Zero(d.g.size());
    for (int k = 0; k < r.count; ++k) {
      const std::size_t b = static_cast<std::size_t>(ids[static_cast<std::size_t>(r.first + k)]);
      if (col_[b] < 0) continue;
      local.segment(d.local_offset[static_cast<std::size_t>(k)], blocks[b].tangent_size) =
          s.segment(col_[b], blocks[b].tangent_size);
    }
    total += local.dot(d.H * local);
  }
  Eigen::VectorXd t;
  for (std::size_t ri = 0; ri < residuals.size(); ++ri) {
    const WindowProblem::Residual& r = residuals[ri];
    const int m = r.cost->num_residuals();
    if (m == 2) {
      Eigen::Vector2d acc = Eigen::Vector2d::Zero();
      for (int k = 0; k < r.count; ++k) {
        const std::size_t slot = static_cast<std::size_t>(r.first + k);
        if (jac_off_[slot] < 0) continue;
        const std::size_t b = static_cast<std::size_t>(ids[slot]);
        const int tn = blocks[b].tangent_size;
        addJs(jac_.data() + jac_off_[slot], 2, tn, s.data() + col_[b], acc.data());
      }
      total += acc.squaredNorm();
      continue;
    }
    t.setZero(m);
    for (int k = 0; k < r.count; ++k) {
      const std::size_t slot = static_cast<std::size_t>(r.first + k);
      if (jac_off_[slot] < 0) continue;
      const std::size_t b = static_cast<std::size_t>(ids[slot]);
      const int tn = blocks[b].tangent_size;
      addJs(jac_.data() + jac_off_[slot], m, tn, s.data() + col_[b], t.data());
    }
    total += t.squaredNorm();
  }
  return total;
}

void WindowSolver::buildReducedSystem(double mu, bool regularize, double min_info,
                                      Eigen::MatrixXd* S, Eigen::VectorXd* rhs,
                                      Eigen::VectorXd* h_dd) const {
  const auto& blocks = problem_.blocks();
  const auto& residuals = problem_.residuals();
  const auto& ids = problem_.blockIds();
  const int n = num_cols_;
  S->setZero(n, n);
  *rhs = -gradient_.head(n);
  h_dd->setZero(num_elim_);
  // H_xx = sum J_a^T J_b over the state blocks of each residual (lower triangle).
  for (std::size_t ri = 0; ri < residuals.size(); ++ri) {
    const WindowProblem::Residual& r = residuals[ri];
    const int m = r.cost->num_residuals();
    for (int a = 0; a < r.count; ++a) {
      const std::size_t sa = static_cast<std::size_t>(r.first + a);
      const std::size_t ba = static_cast<std::size_t>(ids[sa]);
      if (jac_off_[sa] < 0 || blocks[ba].eliminated) continue;
      for (int c = 0; c < r.count; ++c) {
        const std::size_t sc = static_cast<std::size_t>(r.first + c);
        const std::size_t bc = static_cast<std::size_t>(ids[sc]);
        if (jac_off_[sc] < 0 || blocks[bc].eliminated || col_[bc] > col_[ba]) continue;
        addAtB(jac_.data() + jac_off_[sa], blocks[ba].tangent_size, jac_.data() + jac_off_[sc],
               blocks[bc].tangent_size, m, S, col_[ba], col_[bc]);
      }
    }
  }
  for (const DenseTerm& d : dense_) {
    const WindowProblem::Residual& r = residuals[static_cast<std::size_t>(d.residual)];
    for (int a = 0; a < r.count; ++a) {
      const std::size_t ba = static_cast<std::size_t>(ids[static_cast<std::size_t>(r.first + a)]);
      if (col_[ba] < 0) continue;
      for (int c = 0; c < r.count; ++c) {
        const std::size_t bc = static_cast<std::size_t>(ids[static_cast<std::size_t>(r.first + c)]);
        if (col_[bc] < 0 || col_[bc] > col_[ba]) continue;
        S->block(col_[ba], col_[bc], blocks[ba].tangent_size, blocks[bc].tangent_size) +=
            d.H.block(d.local_offset[static_cast<std::size_t>(a)],
                      d.local_offset[static_cast<std::size_t>(c)], blocks[ba].tangent_size,
                      blocks[bc].tangent_size);
      }
    }
  }
  if (regularize) {
    for (int c = 0; c < n; ++c) (*S)(c, c) += mu * std::clamp((*S)(c, c), 1e-6, 1e32);
  }
  // Each eliminated block e: S -= v v^T / h, rhs -= v b_e / h, with h = H_ee, v = H_xe and
  // b = -g (the Schur complement of the scalar block).
  Eigen::VectorXd v = Eigen::VectorXd::Zero(n);
  std::vector<int> touched;
  std::vector<char> seen(blocks.size(), 0);
  for (int e = 0; e < num_elim_; ++e) {
    double h = 0.0;
    touched.clear();
    for (int ti = elim_first_[static_cast<std::size_t>(e)]; ti < elim_first_[static_cast<std::size_t>(e) + 1]; ++ti) {
      const ElimTerm& term = elim_terms_[static_cast<std::size_t>(ti)];
      const Eigen::Map<const Eigen::VectorXd> Jd(jac_.data() + term.jd_offset, term.rows);
      h += Jd.squaredNorm();
      for (int o = term.first; o < term.first + term.count; ++o) {
        const ElimOther& other = elim_others_[static_cast<std::size_t>(o)];
        const std::size_t b = static_cast<std::size_t>(other.block);
        addJtv(jac_.data() + other.jac_offset, term.rows, blocks[b].tangent_size, Jd.data(),
               v.data() + col_[b]);
        if (!seen[b]) {
          seen[b] = 1;
          touched.push_back(static_cast<int>(b));
        }
      }
    }
    if (regularize) h += mu * std::clamp(h, 1e-6, 1e32);
    (*h_dd)[e] = h;
    if (h > min_info) {
      const double g_e = gradient_[n + e];
      const double inv_h = 1.0 / h;
      for (const int b : touched) {
        const int ca = col_[static_cast<std::size_t>(b)];
        const int ta = blocks[static_cast<std::size_t>(b)].tangent_size;
        rhs->segment(ca, ta) += v.segment(ca, ta) * (g_e * inv_h);
        for (const int b2 : touched) {
          const int cb = col_[static_cast<std::size_t>(b2)];
          if (cb > ca) continue;
          const int tb = blocks[static_cast<std::size_t>(b2)].tangent_size;
          if (ta == 6 && tb == 6) {
            S->block<6, 6>(ca, cb).noalias() -=
                (inv_h * v.segment<6>(ca)) * v.segment<6>(cb).transpose();
          } else {
            S->block(ca, cb, ta, tb).noalias() -=
                (inv_h * v.segment(ca, ta)) * v.segment(cb, tb).transpose();
          }
        }
      }
    }
    for (const int b : touched) {
      seen[static_cast<std::size_t>(b)] = 0;
      v.segment(col_[static_cast<std::size_t>(b)], blocks[static_cast<std::size_t>(b)].tangent_size)
          .setZero();
    }
  }
}

bool WindowSolver::gaussNewtonStep(double mu, bool regularize, Eigen::VectorXd* step) {
  const auto& blocks = problem_.blocks();
  const int n = num_cols_;
  Eigen::MatrixXd S;
  Eigen::VectorXd rhs, h_dd;
  buildReducedSystem(mu, regularize, 0.0, &S, &rhs, &h_dd);
  step->setZero(n + num_elim_);
  if (n > 0) {
    const Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> llt(S);
    if (llt.info() != Eigen::Success) return false;
    step->head(n) = llt.solve(rhs);
    if (!step->head(n).allFinite()) return false;
  }
  // Back-substitution: dx_e = (b_e - H_ex dx) / h_e.
  Eigen::VectorXd Js;
  for (int e = 0; e < num_elim_; ++e) {
    const double h = h_dd[e];
    if (!(h > 0.0)) continue;
    double b_e = -gradient_[n + e];
    for (int ti = elim_first_[static_cast<std::size_t>(e)]; ti < elim_first_[static_cast<std::size_t>(e) + 1]; ++ti) {
      const ElimTerm& term = elim_terms_[static_cast<std::size_t>(ti)];
      const Eigen::Map<const Eigen::VectorXd> Jd(jac_.data() + term.jd_offset, term.rows);
      Js.setZero(term.rows);
      for (int o = term.first; o < term.first + term.count; ++o) {
        const ElimOther& other = elim_others_[static_cast<std::size_t>(o)];
        const std::size_t b = static_cast<std::size_t>(other.block);
        addJs(jac_.data() + other.jac_offset, term.rows, blocks[b].tangent_size,
              step->data() + col_[b], Js.data());
      }
      b_e -= Jd.dot(Js);
    }
    (*step)[n + e] = b_e / h;
  }
  return step->allFinite();
}

void WindowSolver::retract(const Eigen::VectorXd& delta, std::vector<double>* out) const {
  const auto& blocks = problem_.blocks();
  *out = x_;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    if (col_[b] < 0) continue;
    const int off = offset_[b];
    if (blocks[b].manifold != nullptr) {
      blocks[b].manifold->Plus(x_.data() + off, delta.data() + col_[b], out->data() + off);
    } else {
      for (int i = 0; i < blocks[b].size; ++i) (*out)[static_cast<std::size_t>(off + i)] += delta[col_[b] + i];
    }
  }
}

// ---------------------------------------------------------------------------------------------
// WindowSolver: the dogleg

WindowSolverSummary WindowSolver::solve(const WindowSolverOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const auto& blocks = problem_.blocks();
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    std::copy(blocks[b].values, blocks[b].values + blocks[b].size, x_.begin() + offset_[b]);
  }
  WindowSolverSummary summary;
  if (!linearize(true)) return summary;  // kFailure, the values untouched
  summary.linearizations = 1;
  summary.initial_cost = cost_;
  summary.termination = WindowSolverTermination::kNoConvergence;
  const int n_all = num_cols_ + num_elim_;
  double radius = options.initial_trust_region_radius;
  bool have_steps = false;
  bool gn_ok = false;
  Eigen::VectorXd gn(n_all), step(n_all), delta(n_all);
  double alpha = 0.0;  // the Cauchy point is -alpha g
  double g_norm = 0.0;
  const Eigen::Map<const Eigen::VectorXd> scale(scale_.data(), n_all);

  for (int iter = 0; iter < options.max_num_iterations; ++iter) {
    if (options.max_solver_time_s > 0.0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
            options.max_solver_time_s) {
      break;
    }
    if (n_all == 0 ||
        (gradient_.array() / scale.array()).abs().maxCoeff() <= options.gradient_tolerance) {
      summary.termination = WindowSolverTermination::kConverged;
      break;
    }
    if (!have_steps) {
      g_norm = gradient_.norm();
      const double Jg = jacobianNormSq(gradient_);
      alpha = Jg > 0.0 ? gradient_.squaredNorm() / Jg : 0.0;
      gn_ok = false;
      for (double mu = options.gauss_newton_mu; mu <= options.max_gauss_newton_mu; mu *= 10.0) {
        if (gaussNewtonStep(mu, true, &gn)) {
          gn_ok = true;
          break;
        }
      }
      have_steps = true;
    }
    ++summary.iterations;
    // The dogleg path: Gauss-Newton inside the region, else the Cauchy direction cut at the
    // radius, else the point of the segment Cauchy -> Gauss-Newton on the boundary.
    const double cauchy_norm = alpha * g_norm;
    if (gn_ok && gn.norm() <= radius) {
      step = gn;
    } else if (!gn_ok || cauchy_norm >= radius || alpha == 0.0) {
      step = -(std::min(alpha > 0.0 ? alpha : std::numeric_limits<double>::infinity(),
                        radius / g_norm)) *
             gradient_;
    } else {
      const Eigen::VectorXd a = -alpha * gradient_;
      const Eigen::VectorXd d = gn - a;
      const double A = d.squaredNorm();
      const double B = a.dot(d);
      const double C = a.squaredNorm() - radius * radius;  // < 0: a is inside the region
      // The positive root of A beta^2 + 2 B beta + C = 0, in the form without cancellation.
      const double disc = std::sqrt(std::max(B * B - A * C, 0.0));
      const double beta = B <= 0.0 ? (disc - B) / A : -C / (B + disc);
      step = a + beta * d;
    }
    const double model_decrease = -(gradient_.dot(step) + 0.5 * jacobianNormSq(step));
    if (model_decrease <= options.function_tolerance * cost_ && gn_ok && gn.norm() <= radius) {
      // Even the full Gauss-Newton step promises less than the function tolerance.
      summary.termination = WindowSolverTermination::kConverged;
      break;
    }
    delta = scale.cwiseProduct(step);
    double x_norm = 0.0;
    for (std::size_t b = 0; b < blocks.size(); ++b) {
      if (col_[b] < 0) continue;
      for (int i = 0; i < blocks[b].size; ++i) {
        x_norm += x_[static_cast<std::size_t>(offset_[b] + i)] * x_[static_cast<std::size_t>(offset_[b] + i)];
      }
    }
    if (delta.norm() <= options.parameter_tolerance * (std::sqrt(x_norm) + options.parameter_tolerance)) {
      summary.termination = WindowSolverTermination::kConverged;
      break;
    }
    retract(delta, &candidate_);
    double new_cost = 0.0;
    const bool evaluated = evaluateCost(candidate_, &new_cost);
    const double ratio = evaluated && model_decrease > 0.0
                             ? (cost_ - new_cost) / model_decrease
                             : -std::numeric_limits<double>::infinity();
    if (ratio > options.min_relative_decrease) {
      ++summary.accepted_steps;
      const double step_norm = step.norm();
      if (ratio > 0.75) {
        radius = std::min(options.max_trust_region_radius, std::max(radius, 3.0 * step_norm));
      } else if (ratio < 0.25) {
        radius = std::max(options.min_trust_region_radius, 0.5 * radius);
      }
      const double old_cost = cost_;
      x_.swap(candidate_);
      cost_ = new_cost;
      const bool function_converged =
          std::abs(old_cost - new_cost) <= options.function_tolerance * old_cost;
      if (function_converged) {
        summary.termination = WindowSolverTermination::kConverged;
        break;
      }
      if (iter + 1 == options.max_num_iterations) break;  // no step follows: no Jacobians needed
      if (!linearize(true)) {
        // Jacobians that cannot be evaluated where the cost could: stop at this point.
        break;
      }
      ++summary.linearizations;
      have_steps = false;
    } else {
      radius *= 0.5;
      if (radius < options.min_trust_region_radius) {
        summary.termination = WindowSolverTermination::kConverged;
        break;
      }
    }
  }
  summary.final_cost = cost_;
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    std::copy(x_.begin() + offset_[b], x_.begin() + offset_[b] + blocks[b].size, blocks[b].values);
  }
  return summary;
}

bool WindowSolver::reducedHessian(Eigen::MatrixXd* S) {
  const auto& blocks = problem_.blocks();
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    std::copy(blocks[b].values, blocks[b].values + blocks[b].size, x_.begin() + offset_[b]);
  }
  if (!linearize(false)) return false;
  Eigen::VectorXd rhs, h_dd;
  buildReducedSystem(0.0, false, 1e-12, S, &rhs, &h_dd);
  S->triangularView<Eigen::StrictlyUpper>() = S->transpose();
  return S->allFinite();
}

// ---------------------------------------------------------------------------------------------
// Ceres

ceres::Solver::Summary solveWithCeres(const WindowProblem& problem, ceres::Solver::Options options) {
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  bool any_eliminated = false;
  for (const WindowProblem::Block& b : problem.blocks()) {
    ceres_problem.AddParameterBlock(b.values, b.size, const_cast<ceres::Manifold*>(b.manifold));
    if (b.constant) ceres_problem.SetParameterBlockConstant(b.values);
    ordering->AddElementToGroup(b.values, b.eliminated ? 0 : 1);
    any_eliminated = any_eliminated || b.eliminated;
  }
  std::vector<double*> blocks;
  for (const WindowProblem::Residual& r : problem.residuals()) {
    blocks.clear();
    for (int k = 0; k < r.count; ++k) {
      blocks.push_back(problem.blocks()[static_cast<std::size_t>(
          problem.blockIds()[static_cast<std::size_t>(r.first + k)])].values);
    }
    ceres_problem.AddResidualBlock(const_cast<ceres::CostFunction*>(r.cost),
                                   const_cast<ceres::LossFunction*>(r.loss), blocks);
  }
  // The Schur complement eliminates the inverse depths, and only them (left to itself Ceres
  // picks its own independent set, which put other blocks in the eliminated group too and fell
  // back to its generic SchurEliminator<-1,-1,-1>).
  if (any_eliminated && options.linear_solver_type == ceres::DENSE_SCHUR) {
    options.linear_solver_ordering = ordering;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(options, &ceres_problem, &summary);
  return summary;
}

}  // namespace vins::estimator

#include "vins/sim/spline_fit.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vins/sim/so3.h"

namespace vins::sim {

namespace {

using SpMat = Eigen::SparseMatrix<double>;
using Triplet = Eigen::Triplet<double>;
using Mat12 = Eigen::Matrix<double, 12, 12>;
using Vec12 = Eigen::Matrix<double, 12, 1>;

/// Orientation on a segment from its first control rotation and the three relative rotation
/// vectors e_j = Log(q_{j-1}^-1 q_j).
Eigen::Quaterniond orientationFromDeltas(const Eigen::Quaterniond& q0,
                                         const std::array<Eigen::Vector3d, 3>& e, double u) {
  Eigen::Vector4d Bc;
  CubicBSplineTrajectory::cumulativeBasis(u, &Bc, nullptr, nullptr);
  return q0 * expSO3(Bc[1] * e[0]) * expSO3(Bc[2] * e[1]) * expSO3(Bc[3] * e[2]);
}

std::array<Eigen::Vector3d, 3> deltas(const std::array<Eigen::Quaterniond, 4>& q) {
  return {logSO3(q[0].conjugate() * q[1]), logSO3(q[1].conjugate() * q[2]),
          logSO3(q[2].conjugate() * q[3])};
}

struct SegmentSamples {
  std::vector<size_t> index;  // into the samples
  std::vector<double> u;
};

/// Residual vector of one segment: 3 per sample, then 3 for the angular jerk (if enabled).
Eigen::VectorXd segmentRotationResiduals(const std::array<Eigen::Quaterniond, 4>& q,
                                         const SegmentSamples& seg,
                                         const std::vector<PoseSample>& samples, double w_sample,
                                         double w_jerk) {
  const auto e = deltas(q);
  const size_t n = seg.index.size();
  Eigen::VectorXd r(3 * n + (w_jerk > 0.0 ? 3 : 0));
  for (size_t m = 0; m < n; ++m) {
    const Eigen::Quaterniond qs = orientationFromDeltas(q[0], e, seg.u[m]);
    r.segment<3>(3 * m) = w_sample * logSO3(samples[seg.index[m]].q_w_b.conjugate() * qs);
  }
  if (w_jerk > 0.0) r.tail<3>() = w_jerk * (e[2] - 2.0 * e[1] + e[0]);
  return r;
}

void validate(const SplineFitOptions& o) {
  if (!std::isfinite(o.knot_spacing_s) || !(o.position_sigma_m > 0.0) ||
      !(o.rotation_sigma_rad > 0.0) || o.max_iterations < 1) {
    throw std::invalid_argument(
        "SplineFitOptions: knot_spacing_s must be finite, position_sigma_m and rotation_sigma_rad "
        "> 0, max_iterations >= 1");
  }
}

}  // namespace

PoseSample interpolatePose(const std::vector<PoseSample>& samples, int64_t t_ns) {
  if (samples.empty()) throw std::invalid_argument("interpolatePose: no samples");
  if (t_ns <= samples.front().t_ns) return samples.front();
  if (t_ns >= samples.back().t_ns) return samples.back();
  const auto it = std::upper_bound(samples.begin(), samples.end(), t_ns,
                                   [](int64_t t, const PoseSample& s) { return t < s.t_ns; });
  const PoseSample& b = *it;
  const PoseSample& a = *(it - 1);
  const double f = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  PoseSample out = a;
  out.t_ns = t_ns;
  out.p_w_b = (1.0 - f) * a.p_w_b + f * b.p_w_b;
  out.q_w_b = a.q_w_b.slerp(f, b.q_w_b).normalized();
  out.v_w = (1.0 - f) * a.v_w + f * b.v_w;
  out.gyro_bias_rad_s = (1.0 - f) * a.gyro_bias_rad_s + f * b.gyro_bias_rad_s;
  out.accel_bias_m_s2 = (1.0 - f) * a.accel_bias_m_s2 + f * b.accel_bias_m_s2;
  return out;
}

CubicBSplineTrajectory fitSpline(const std::vector<PoseSample>& samples,
                                 const SplineFitOptions& options, SplineFitReport* report) {
  validate(options);
  if (samples.size() < 2) throw std::invalid_argument("fitSpline: need at least 2 samples");
  double dt = options.knot_spacing_s;
  if (dt <= 0.0) {
    std::vector<int64_t> gaps(samples.size() - 1);
    for (size_t m = 1; m < samples.size(); ++m) gaps[m - 1] = samples[m].t_ns - samples[m - 1].t_ns;
    std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
    dt = std::clamp(1e-9 * static_cast<double>(gaps[gaps.size() / 2]), 0.025, 0.1);
  }
  const int64_t t0_ns = samples.front().t_ns;
  const double span_s = 1e-9 * static_cast<double>(samples.back().t_ns - t0_ns);
  const int n_seg = std::max(1, static_cast<int>(std::ceil(span_s / dt - 1e-9)));
  const int N = n_seg + 3;

  // Samples per segment.
  std::vector<SegmentSamples> segs(n_seg);
  for (size_t m = 0; m < samples.size(); ++m) {
    const double x = 1e-9 * static_cast<double>(samples[m].t_ns - t0_ns) / dt;
    const int i = std::clamp(static_cast<int>(std::floor(x)), 0, n_seg - 1);
    segs[i].index.push_back(m);
    segs[i].u.push_back(x - i);
  }

  // ---- Position: one sparse normal system, three right-hand sides.
  const double wp = 1.0 / (options.position_sigma_m * options.position_sigma_m);
  const bool use_vel = options.velocity_sigma_m_s > 0.0;
  const double wv = use_vel ? 1.0 / (options.velocity_sigma_m_s * options.velocity_sigma_m_s) : 0;
  const double wj = options.jerk_sigma_m_s3 > 0.0
                        ? 1.0 / (options.jerk_sigma_m_s3 * options.jerk_sigma_m_s3) : 0.0;
  std::vector<Triplet> trip;
  trip.reserve(static_cast<size_t>(n_seg) * 16 + N);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(N, 3);
  const Eigen::Vector4d jerk_row(-1.0 / (dt * dt * dt), 3.0 / (dt * dt * dt),
                                 -3.0 / (dt * dt * dt), 1.0 / (dt * dt * dt));
  for (int i = 0; i < n_seg; ++i) {
    Eigen::Matrix4d H = wj * jerk_row * jerk_row.transpose();
    Eigen::Matrix<double, 4, 3> b = Eigen::Matrix<double, 4, 3>::Zero();
    for (size_t m = 0; m < segs[i].index.size(); ++m) {
      const PoseSample& s = samples[segs[i].index[m]];
      Eigen::Vector4d B, dB;
      CubicBSplineTrajectory::basis(segs[i].u[m], &B, &dB, nullptr);
      H += wp * B * B.transpose();
      b += wp * B * s.p_w_b.transpose();
      if (use_vel && s.has_velocity) {
        dB /= dt;
        H += wv * dB * dB.transpose();
        b += wv * dB * s.v_w.transpose();
      }
    }
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) trip.emplace_back(i + r, i + c, H(r, c));
      rhs.row(i + r) += b.row(r);
    }
  }
  // A tiny ridge keeps control points that no sample or penalty reaches well defined.
  for (int k = 0; k < N; ++k) trip.emplace_back(k, k, 1e-9 * wp);
  SpMat Hp(N, N);
  Hp.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<SpMat> ldlt_p(Hp);
  if (ldlt_p.info() != Eigen::Success) throw std::runtime_error("fitSpline: position solve failed");
  // Ridge toward zero would pull isolated points to the origin: solve for offsets from the mean.
  const Eigen::RowVector3d mean = [&] {
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    for (const auto& s : samples) acc += s.p_w_b;
    return Eigen::RowVector3d((acc / static_cast<double>(samples.size())).transpose());
  }();
  Eigen::MatrixXd rhs_centered = rhs - Hp * Eigen::MatrixXd(Eigen::VectorXd::Ones(N) * mean);
  const Eigen::MatrixXd P = ldlt_p.solve(rhs_centered).rowwise() + mean;
  std::vector<Eigen::Vector3d> p_ctrl(N);
  for (int k = 0; k < N; ++k) p_ctrl[k] = P.row(k).transpose();

  // ---- Orientation: initial control rotations slerp the samples at the control-point times.
  std::vector<Eigen::Quaterniond> q_ctrl(N);
  for (int k = 0; k < N; ++k) {
    const int64_t tk = t0_ns + std::llround((k - 1) * dt * 1e9);
    q_ctrl[k] = interpolatePose(samples, tk).q_w_b;
  }
  const double w_r = 1.0 / options.rotation_sigma_rad;
  const double w_aj = options.angular_jerk_sigma_rad_s3 > 0.0
                          ? 1.0 / (options.angular_jerk_sigma_rad_s3 * dt * dt * dt) : 0.0;
  auto segQ = [&](const std::vector<Eigen::Quaterniond>& q, int i) {
    return std::array<Eigen::Quaterniond, 4>{q[i], q[i + 1], q[i + 2], q[i + 3]};
  };
  auto totalCost = [&](const std::vector<Eigen::Quaterniond>& q) {
    double c = 0.0;
    for (int i = 0; i < n_seg; ++i) {
      c += segmentRotationResiduals(segQ(q, i), segs[i], samples, w_r, w_aj).squaredNorm();
    }
    return c;
  };
  double cost = totalCost(q_ctrl);
  double lambda = 1e-6;
  int iterations_done = 0;
  const double h = 1e-6;
  bool converged = false;
  for (int iter = 0; iter < options.max_iterations && !converged; ++iter) {
    std::vector<Triplet> tr;
    tr.reserve(static_cast<size_t>(n_seg) * 144 + 3 * N);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(3 * N);
    for (int i = 0; i < n_seg; ++i) {
      const auto q4 = segQ(q_ctrl, i);
      const Eigen::VectorXd r0 = segmentRotationResiduals(q4, segs[i], samples, w_r, w_aj);
      Eigen::MatrixXd J(r0.size(), 12);
      for (int c = 0; c < 12; ++c) {
        auto qp = q4, qm = q4;
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d[c % 3] = h;
        qp[c / 3] = qp[c / 3] * expSO3(d);
        qm[c / 3] = qm[c / 3] * expSO3(-d);
        J.col(c) = (segmentRotationResiduals(qp, segs[i], samples, w_r, w_aj) -
                    segmentRotationResiduals(qm, segs[i], samples, w_r, w_aj)) /
                   (2.0 * h);
      }
      const Mat12 H = J.transpose() * J;
      const Vec12 b = J.transpose() * r0;
      for (int r = 0; r < 12; ++r) {
        for (int c = 0; c < 12; ++c) tr.emplace_back(3 * i + r, 3 * i + c, H(r, c));
      }
      g.segment<12>(3 * i) += b;
    }
    SpMat H(3 * N, 3 * N);
    H.setFromTriplets(tr.begin(), tr.end());
    const double diag_mean = H.diagonal().mean();
    bool improved = false;
    for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
      SpMat Hd = H;
      for (int k = 0; k < 3 * N; ++k) Hd.coeffRef(k, k) += lambda * diag_mean + 1e-12;
      Eigen::SimplicialLDLT<SpMat> ldlt(Hd);
      if (ldlt.info() != Eigen::Success) {
        lambda *= 10.0;
        continue;
      }
      const Eigen::VectorXd delta = -ldlt.solve(g);
      std::vector<Eigen::Quaterniond> q_new = q_ctrl;
      for (int k = 0; k < N; ++k) {
        q_new[k] = (q_new[k] * expSO3(delta.segment<3>(3 * k))).normalized();
      }
      const double new_cost = totalCost(q_new);
      if (new_cost <= cost) {
        improved = true;
        const double rel = (cost - new_cost) / std::max(cost, 1e-300);
        q_ctrl.swap(q_new);
        cost = new_cost;
        lambda = std::max(lambda * 0.1, 1e-12);
        ++iterations_done;
        converged = rel < 1e-6 || delta.cwiseAbs().maxCoeff() < 1e-10;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }

  CubicBSplineTrajectory traj(t0_ns, dt, std::move(p_ctrl), std::move(q_ctrl));
  if (report) {
    *report = evaluateFit(traj, samples);
    report->iterations = iterations_done;
  }
  return traj;
}

SplineFitReport evaluateFit(const CubicBSplineTrajectory& traj,
                            const std::vector<PoseSample>& samples) {
  SplineFitReport rep;
  rep.num_control_points = traj.numControlPoints();
  double sp = 0.0, sr = 0.0;
  for (const auto& s : samples) {
    if (s.t_ns < traj.startNs() || s.t_ns > traj.endNs()) continue;
    const double t = traj.toSeconds(s.t_ns);
    const double ep = (traj.position(t) - s.p_w_b).norm();
    const double er = angleBetween(traj.orientation(t), s.q_w_b);
    sp += ep * ep;
    sr += er * er;
    rep.position_max_m = std::max(rep.position_max_m, ep);
    rep.rotation_max_rad = std::max(rep.rotation_max_rad, er);
    ++rep.num_samples;
  }
  if (rep.num_samples > 0) {
    rep.position_rms_m = std::sqrt(sp / static_cast<double>(rep.num_samples));
    rep.rotation_rms_rad = std::sqrt(sr / static_cast<double>(rep.num_samples));
  }
  return rep;
}

}  // namespace vins::sim

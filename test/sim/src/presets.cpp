#include "vins/sim/presets.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <stdexcept>

#include "vins/sim/io.h"
#include "vins/sim/so3.h"
#include "vins/sim/spline_fit.h"

namespace vins::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kKnotSpacing_s = 0.05;

/// s(t) = offset + sum_i A_i sin(2 pi f_i t + phi_i) + slope t.
struct SineSum {
  double offset = 0.0;
  double slope = 0.0;
  std::vector<Eigen::Vector3d> terms;  // (amplitude, frequency [Hz], phase [rad])
  double value(double t) const {
    double v = offset + slope * t;
    for (const auto& c : terms) v += c[0] * std::sin(2.0 * kPi * c[1] * t + c[2]);
    return v;
  }
  double rate(double t) const {
    double v = slope;
    for (const auto& c : terms) {
      v += c[0] * 2.0 * kPi * c[1] * std::cos(2.0 * kPi * c[1] * t + c[2]);
    }
    return v;
  }
};

/// A procedural motion: position and ZYX Euler angles as sums of sinusoids, each on its own time
/// scale from a common start phase: position time s_p = scale_p t + offset, rotation time
/// s_r = scale_r t + offset.
/// The procedural motion orients a frame with x forward and z up; the body is EuRoC's IMU frame
/// mounted on it: body x up, body y right, body z forward (where EuRoC's cam0 looks, T_BS).
Eigen::Quaterniond eurocBodyMount() {
  Eigen::Matrix3d R;  // columns: body x, y, z in the motion frame
  R << 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0;
  return Eigen::Quaterniond(R);
}

struct Motion {
  SineSum pos[3];
  SineSum yaw, pitch, roll;
  double time_scale_pos = 1.0;
  double time_scale_rot = 1.0;
  double t_offset = 0.0;

  Eigen::Vector3d position(double t) const {
    const double s = time_scale_pos * t + t_offset;
    return Eigen::Vector3d(pos[0].value(s), pos[1].value(s), pos[2].value(s));
  }
  Eigen::Vector3d velocity(double t) const {
    const double s = time_scale_pos * t + t_offset;
    return time_scale_pos * Eigen::Vector3d(pos[0].rate(s), pos[1].rate(s), pos[2].rate(s));
  }
  Eigen::Quaterniond orientation(double t) const {
    const double s = time_scale_rot * t + t_offset;
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw.value(s), Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(pitch.value(s), Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(roll.value(s), Eigen::Vector3d::UnitX()));
  }
  /// Body rate from ZYX Euler rates:
  /// omega_b = Rx^T Ry^T [0, 0, yaw'] + Rx^T [0, pitch', 0] + [roll', 0, 0].
  Eigen::Vector3d bodyRate(double t) const {
    const double s = time_scale_rot * t + t_offset;
    const double th = pitch.value(s), ph = roll.value(s);
    const double dps = time_scale_rot * yaw.rate(s), dth = time_scale_rot * pitch.rate(s),
                 dph = time_scale_rot * roll.rate(s);
    return Eigen::Vector3d(dph - dps * std::sin(th),
                           dth * std::cos(ph) + dps * std::cos(th) * std::sin(ph),
                           -dth * std::sin(ph) + dps * std::cos(th) * std::cos(ph));
  }
};

/// Random amplitudes with sum |A| = total, frequencies in [f_lo, f_hi] Hz (or harmonics of
/// f_base when f_base > 0), random phases.
SineSum randomSines(std::mt19937& rng, int n, double total, double f_lo, double f_hi,
                    double f_base = 0.0, int max_harmonic = 3) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  SineSum s;
  std::vector<double> w(n);
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += (w[i] = 0.3 + uni(rng));
  for (int i = 0; i < n; ++i) {
    double f;
    if (f_base > 0.0) {
      f = f_base * (1 + (i % max_harmonic));
    } else {
      f = f_lo + (f_hi - f_lo) * uni(rng);
    }
    s.terms.emplace_back(total * w[i] / sum, f, 2.0 * kPi * uni(rng));
  }
  return s;
}

struct ProceduralSpec {
  double duration_s;
  bool periodic;            // loop: harmonics of 1 / lap_s
  double lap_s;             // loop only
  double pos_f_lo, pos_f_hi;
  double rot_f_lo, rot_f_hi;
  double target_speed;      // <= 0: keep the natural time scale (loop)
  double target_rate;
  double drift_m;           // loop: slow, non-periodic lap-to-lap drift amplitude
  double jitter_m = 0.0;    // small fast position terms (0.6-1.6 Hz) like a MAV's, which vary
                            // the acceleration within a window (scale observability)
};

void peaks(const Motion& m, double t0, double t1, double step, double* vmax, double* wmax,
           double* vmin = nullptr, double* wmin = nullptr) {
  *vmax = *wmax = 0.0;
  if (vmin) *vmin = 1e300;
  if (wmin) *wmin = 1e300;
  for (double t = t0; t <= t1 + 1e-12; t += step) {
    const double v = m.velocity(t).norm(), w = m.bodyRate(t).norm();
    *vmax = std::max(*vmax, v);
    *wmax = std::max(*wmax, w);
    if (vmin) *vmin = std::min(*vmin, v);
    if (wmin) *wmin = std::min(*wmin, w);
  }
}

SimTrajectory makeProcedural(const std::string& name, const ProceduralSpec& spec, uint32_t seed) {
  // The name is mixed into the seed so that presets differ for the same seed.
  uint32_t name_hash = 2166136261u;  // FNV-1a: portable, unlike std::hash
  for (unsigned char c : name) name_hash = (name_hash ^ c) * 16777619u;
  std::seed_seq seq{seed, name_hash};
  std::mt19937 rng(seq);
  // The jitter has its own stream, so that it leaves the rest of the motion as it was.
  std::seed_seq jitter_seq{seed, name_hash, 0x6a697474u};
  std::mt19937 jitter_rng(jitter_seq);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const Hall hall;
  const Eigen::Vector3d lo = hall.min_m.array() + hall.margin_m;
  const Eigen::Vector3d hi = hall.max_m.array() - hall.margin_m;
  const Eigen::Vector3d center = 0.5 * (lo + hi);
  const Eigen::Vector3d half = 0.5 * (hi - lo);

  Motion m;
  const double fb = spec.periodic ? 1.0 / spec.lap_s : 0.0;
  for (int a = 0; a < 3; ++a) {
    // Use 96 % of the room, minus the drift allowance; z a little less (floor/ceiling).
    const double fill = (a == 2 ? 0.85 : 0.96) * half[a] - spec.drift_m - spec.jitter_m;
    m.pos[a] = randomSines(rng, 3, fill, spec.pos_f_lo, spec.pos_f_hi, fb, a == 2 ? 3 : 2);
    if (spec.jitter_m > 0.0) {
      for (const auto& term : randomSines(jitter_rng, 3, spec.jitter_m, 0.6, 1.6).terms) {
        m.pos[a].terms.push_back(term);
      }
    }
    m.pos[a].offset = center[a];
    if (spec.drift_m > 0.0) {
      m.pos[a].terms.emplace_back(spec.drift_m, 1.0 / spec.duration_s, 2.0 * kPi * uni(rng));
    }
  }
  if (spec.periodic) {
    // One full turn per lap (the camera sweeps every wall), plus periodic wiggles.
    m.yaw = randomSines(rng, 2, 0.6, 0, 0, fb, 3);
    m.yaw.slope = (uni(rng) < 0.5 ? -1.0 : 1.0) * 2.0 * kPi / spec.lap_s;
    m.pitch = randomSines(rng, 2, 0.30, 0, 0, 2.0 * fb, 4);
    m.roll = randomSines(rng, 2, 0.30, 0, 0, 3.0 * fb, 4);
  } else {
    m.yaw = randomSines(rng, 3, 2.5, spec.rot_f_lo, spec.rot_f_hi);
    m.pitch = randomSines(rng, 2, 0.30, spec.rot_f_lo * 1.5, spec.rot_f_hi * 2.0);
    m.roll = randomSines(rng, 2, 0.30, spec.rot_f_lo * 1.5, spec.rot_f_hi * 2.0);
  }
  m.yaw.offset = 2.0 * kPi * uni(rng);

  // Start phase and time scales. For sums of sinusoids the peak speed scales exactly linearly with
  // the time scale, and so does the body rate (the angles are only re-timed), so a few fixed-point
  // steps on the window actually flown make the peaks hit the targets. A candidate start phase is
  // kept when speed and rate stay above 0.4 (margin over the 0.3 asked) through the first second.
  // Loop keeps its natural time scale (lap period) and only searches the start phase.
  double best_score = -1.0, best_offset = 0.0, best_sp = 1.0, best_sr = 1.0;
  for (int k = 0; k < 200; ++k) {
    m.t_offset = 0.37 * k;
    m.time_scale_pos = m.time_scale_rot = 1.0;
    if (spec.target_speed > 0.0) {
      for (int it = 0; it < 4; ++it) {
        double vmax, wmax;
        peaks(m, 0.0, spec.duration_s, 0.02, &vmax, &wmax);
        m.time_scale_pos *= spec.target_speed / vmax;
        m.time_scale_rot *= spec.target_rate / wmax;
      }
    }
    double vmax, wmax, vmin, wmin;
    peaks(m, 0.0, 1.0, 0.01, &vmax, &wmax, &vmin, &wmin);
    const double score = std::min(vmin / 0.4, wmin / 0.4);
    if (score > best_score) {
      best_score = score;
      best_offset = m.t_offset;
      best_sp = m.time_scale_pos;
      best_sr = m.time_scale_rot;
    }
    if (score >= 1.0) break;
  }
  m.t_offset = best_offset;
  m.time_scale_pos = best_sp;
  m.time_scale_rot = best_sr;

  // Control points k at (k - 1) dt cover [-dt, duration + 2 dt].
  const int n_seg = static_cast<int>(std::ceil(spec.duration_s / kKnotSpacing_s - 1e-9));
  std::vector<Eigen::Vector3d> p(n_seg + 3);
  std::vector<Eigen::Quaterniond> q(n_seg + 3);
  for (int k = 0; k < n_seg + 3; ++k) {
    const double t = (k - 1) * kKnotSpacing_s;
    p[k] = m.position(t).cwiseMax(lo).cwiseMin(hi);
    q[k] = m.orientation(t) * eurocBodyMount();
    if (k > 0 && q[k].coeffs().dot(q[k - 1].coeffs()) < 0.0) q[k].coeffs() *= -1.0;
  }
  SimTrajectory out;
  out.name = name;
  out.spline = CubicBSplineTrajectory(kPresetStartNs, kKnotSpacing_s, std::move(p), std::move(q));
  out.start_ns = kPresetStartNs;
  out.end_ns = kPresetStartNs + std::llround(spec.duration_s * 1e9);
  out.procedural = true;
  double vmax, wmax;
  peaks(m, 0.0, spec.duration_s, 0.01, &vmax, &wmax);
  out.advertised_speed_m_s = spec.target_speed > 0.0 ? spec.target_speed : vmax;
  out.advertised_rate_rad_s = spec.target_rate > 0.0 ? spec.target_rate : wmax;
  return out;
}

SimTrajectory makeReplay(const std::string& name, const std::string& file,
                         const SplineFitOptions& options) {
  if (!std::filesystem::exists(file)) {
    throw std::runtime_error("preset " + name + " needs the real ground truth " + file);
  }
  const std::vector<PoseSample> gt = readGroundTruth(file);
  SimTrajectory out;
  out.name = name;
  out.spline = fitSpline(gt, options);
  out.start_ns = out.spline.startNs();
  out.end_ns = std::min(out.spline.endNs(), gt.back().t_ns);
  out.procedural = false;
  // Real recordings start at rest (MH_01 on the floor, V1_01 hovering); VINS initializes from a
  // moving start, so the replay begins kReplayLeadS before the speed first exceeds
  // kReplayStartSpeedMps.
  constexpr double kReplayStartSpeedMps = 0.3;
  constexpr int64_t kReplayLeadNs = 300'000'000;
  for (int64_t t = out.start_ns; t < out.end_ns; t += 10'000'000) {
    if (out.spline.evaluateNs(t).v_w.norm() > kReplayStartSpeedMps) {
      out.start_ns = std::max(out.start_ns, t - kReplayLeadNs);
      break;
    }
  }
  peakSpeedAndRate(out, 0.01, &out.advertised_speed_m_s, &out.advertised_rate_rad_s);
  return out;
}

}  // namespace

bool Hall::containsWithMargin(const Eigen::Vector3d& p, double tol) const {
  return ((p.array() >= min_m.array() + margin_m - tol) &&
          (p.array() <= max_m.array() - margin_m + tol))
      .all();
}

std::vector<std::string> presetNames() {
  return {"short", "loop", "loop_long", "fast", "mh01", "v101"};
}

SimTrajectory makePreset(const std::string& name, uint32_t seed,
                         const std::string& shared_data_dir) {
  if (name == "short") {
    return makeProcedural(name, {20.0, false, 0.0, 0.06, 0.20, 0.05, 0.20, 1.2, 1.0, 0.0, 0.05},
                          seed);
  }
  if (name == "loop") {
    return makeProcedural(name, {75.0, true, 25.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.08}, seed);
  }
  if (name == "loop_long") {  // the long run (scripts/long_run.sh): 72 laps, --duration cuts it
    return makeProcedural(name, {1800.0, true, 25.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.08}, seed);
  }
  if (name == "fast") {
    return makeProcedural(name, {40.0, false, 0.0, 0.08, 0.30, 0.08, 0.30, 2.5, 2.0, 0.0, 0.06},
                          seed);
  }
  const std::filesystem::path gt_dir = std::filesystem::path(shared_data_dir) / "euroc_gt";
  if (name == "mh01") {
    return makeReplay(name, (gt_dir / "MH_01_easy.txt").string(), SplineFitOptions{});
  }
  if (name == "v101") {
    return makeReplay(name, (gt_dir / "V1_01_easy.csv").string(), SplineFitOptions{});
  }
  std::string names;
  for (const auto& n : presetNames()) names += " " + n;
  throw std::invalid_argument("unknown preset '" + name + "' (known:" + names + ")");
}

void peakSpeedAndRate(const SimTrajectory& traj, double step_s, double* speed_m_s,
                      double* rate_rad_s) {
  *speed_m_s = *rate_rad_s = 0.0;
  const double t0 = traj.spline.toSeconds(traj.start_ns);
  const double t1 = traj.spline.toSeconds(traj.end_ns);
  for (double t = t0; t <= t1; t += step_s) {
    const TrajectoryState s = traj.spline.evaluate(t);
    *speed_m_s = std::max(*speed_m_s, s.v_w.norm());
    *rate_rad_s = std::max(*rate_rad_s, s.omega_b.norm());
  }
}

}  // namespace vins::sim

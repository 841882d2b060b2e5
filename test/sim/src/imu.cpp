#include "vins/sim/imu.h"

#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

namespace vins::sim {

int64_t ImuNoiseParams::periodNs() const { return std::llround(1e9 / rate_hz); }

double ImuNoiseParams::vinsAccW() const { return accelerometer_random_walk * std::sqrt(rate_hz); }

double ImuNoiseParams::vinsGyrW() const { return gyroscope_random_walk * std::sqrt(rate_hz); }

void ImuNoiseParams::validate() const {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) {
    throw std::invalid_argument("ImuNoiseParams: rate_hz must be positive");
  }
  if (!(gyroscope_noise_density >= 0.0) || !(gyroscope_random_walk >= 0.0) ||
      !(accelerometer_noise_density >= 0.0) || !(accelerometer_random_walk >= 0.0)) {
    throw std::invalid_argument("ImuNoiseParams: noise densities and random walks must be >= 0");
  }
  if (!initial_gyro_bias_rad_s.allFinite() || !initial_accel_bias_m_s2.allFinite()) {
    throw std::invalid_argument("ImuNoiseParams: initial biases must be finite");
  }
}

Eigen::Vector3d specificForce(const TrajectoryState& s, double gravity_m_s2) {
  const Eigen::Vector3d g_w(0.0, 0.0, -gravity_m_s2);
  return s.q_w_b.conjugate() * (s.a_w - g_w);
}

ImuSimulation synthesizeImu(const CubicBSplineTrajectory& traj, int64_t start_ns, int64_t end_ns,
                            const ImuNoiseParams& params) {
  params.validate();
  if (end_ns < start_ns) {
    std::ostringstream os;
    os << "synthesizeImu: empty interval [" << start_ns << ", " << end_ns << "] ns";
    throw std::invalid_argument(os.str());
  }
  const int64_t period_ns = params.periodNs();
  const size_t n = static_cast<size_t>((end_ns - start_ns) / period_ns) + 1;
  std::vector<int64_t> stamps(n);
  for (size_t k = 0; k < n; ++k) stamps[k] = start_ns + static_cast<int64_t>(k) * period_ns;
  return synthesizeImuAtStamps(traj, stamps, params);
}

ImuSimulation synthesizeImuAtStamps(const CubicBSplineTrajectory& traj,
                                    const std::vector<int64_t>& stamps_ns,
                                    const ImuNoiseParams& params) {
  params.validate();
  for (size_t k = 0; k < stamps_ns.size(); ++k) {
    if (stamps_ns[k] < traj.startNs() || stamps_ns[k] > traj.endNs() ||
        (k > 0 && stamps_ns[k] <= stamps_ns[k - 1])) {
      std::ostringstream os;
      os << "synthesizeImuAtStamps: stamp " << k << " (" << stamps_ns[k]
         << " ns) is outside the trajectory [" << traj.startNs() << ", " << traj.endNs()
         << "] ns or not increasing";
      throw std::invalid_argument(os.str());
    }
  }
  const size_t n = stamps_ns.size();
  const double nominal_dt = 1e-9 * static_cast<double>(params.periodNs());

  std::mt19937 rng(params.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto gauss3 = [&](double sigma) {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = sigma * normal(rng);  // fixed draw order: x, y, z
    return v;
  };

  ImuSimulation out;
  out.measured.reserve(n);
  out.ideal.reserve(n);
  out.gyro_bias_rad_s.reserve(n);
  out.accel_bias_m_s2.reserve(n);
  Eigen::Vector3d bg = params.initial_gyro_bias_rad_s;
  Eigen::Vector3d ba = params.initial_accel_bias_m_s2;
  for (size_t k = 0; k < n; ++k) {
    const int64_t t_ns = stamps_ns[k];
    const double dt =
        k == 0 ? nominal_dt : 1e-9 * static_cast<double>(stamps_ns[k] - stamps_ns[k - 1]);
    if (k > 0 && !params.zero_noise) {
      // Random walk over the interval since the previous sample.
      bg += gauss3(params.gyroscope_random_walk * std::sqrt(dt));
      ba += gauss3(params.accelerometer_random_walk * std::sqrt(dt));
    }
    const TrajectoryState s = traj.evaluateNs(t_ns);
    ImuSample ideal;
    ideal.t_ns = t_ns;
    ideal.gyro_rad_s = s.omega_b;
    ideal.accel_m_s2 = specificForce(s, params.gravity_m_s2);

    ImuSample meas = ideal;
    meas.gyro_rad_s += bg;
    meas.accel_m_s2 += ba;
    if (!params.zero_noise) {
      meas.gyro_rad_s += gauss3(params.gyroscope_noise_density / std::sqrt(dt));
      meas.accel_m_s2 += gauss3(params.accelerometer_noise_density / std::sqrt(dt));
    }
    out.ideal.push_back(ideal);
    out.measured.push_back(meas);
    out.gyro_bias_rad_s.push_back(bg);
    out.accel_bias_m_s2.push_back(ba);
  }
  return out;
}

}  // namespace vins::sim

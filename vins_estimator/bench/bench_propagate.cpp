// vins_propagate_bench: the cost the estimator node adds to every IMU sample on its way to
// /vins_estimator/imu_propagate (ROS transport aside), on one core:
//  - propagate(): one midpoint step from the newest state (every IMU message);
//  - re-seed: after each solved frame the propagator restarts from the new state and catches up
//    with the samples received meanwhile (the node does it under the same mutex, so an IMU
//    message arriving then waits for it): reset() plus K propagate() calls, K = 10 and 40
//    (50 ms and 200 ms of 200 Hz IMU behind the solve).
// Prints median and 95th percentile in microseconds.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "vins/common/sample_stats.h"
#include "vins/estimator/imu_propagator.h"
#include "vins/estimator/imu_types.h"

namespace est = vins::estimator;
using Clock = std::chrono::steady_clock;

namespace {

std::vector<est::ImuSample> makeImu(int n) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<est::ImuSample> imu;
  for (int i = 0; i < n; ++i) {
    est::ImuSample s;
    s.t_ns = 1'000'000'000LL + 5'000'000LL * i;
    const double t = 0.005 * i;
    s.acc_mps2 = Eigen::Vector3d(9.81 + std::sin(t), 0.3 * std::cos(2 * t), noise(rng));
    s.gyr_radps = Eigen::Vector3d(0.2 * std::sin(t), noise(rng), 0.1);
    imu.push_back(s);
  }
  return imu;
}

void print(const char* name, const std::vector<double>& us) {
  const vins::SampleStats s = vins::sampleStats(us);
  std::printf("%-42s %10.3f %10.3f %8zu\n", name, s.median, s.p95, us.size());
}

}  // namespace

int main() {
  const std::vector<est::ImuSample> imu = makeImu(20000);
  est::NavState start;
  start.t_ns = imu.front().t_ns;
  start.v_w = Eigen::Vector3d(0.5, 0.1, 0.0);
  est::ImuPropagator prop(est::gravityWorld(9.81));

  std::vector<double> step_us;
  prop.reset(start, imu.front());
  for (std::size_t i = 1; i < imu.size(); ++i) {
    const auto t0 = Clock::now();
    const auto s = prop.propagate(imu[i]);
    step_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    if (!s) return 1;
  }
  std::printf("vins_propagate_bench: %zu IMU samples at 200 Hz, one thread\n", imu.size());
  std::printf("%-42s %10s %10s %8s\n", "step [us]", "median", "p95", "count");
  print("propagate() (per IMU message)", step_us);
  for (const int k : {10, 40}) {
    std::vector<double> reseed_us;
    for (std::size_t i = 0; i + static_cast<std::size_t>(k) + 1 < imu.size(); i += 20) {
      est::NavState seed = start;
      seed.t_ns = imu[i].t_ns;
      const auto t0 = Clock::now();
      prop.reset(seed, imu[i]);
      for (int j = 1; j <= k; ++j) prop.propagate(imu[i + static_cast<std::size_t>(j)]);
      reseed_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
    char name[64];
    std::snprintf(name, sizeof(name), "re-seed + catch up %d samples", k);
    print(name, reseed_us);
  }
  return 0;
}

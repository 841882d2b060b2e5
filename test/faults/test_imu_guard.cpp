// ImuGuard: every kind of bad sample is dropped and counted, gaps are bridged or re-initialize,
// a far-future stamp is told from a gap, a clock that goes back for good is accepted, and the
// messages are rate-limited by data time. Also the RateLimitedCounter itself.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "vins/common/rate_limited_log.h"
#include "vins/estimator/imu_guard.h"
#include "vins/estimator/measurement_sync.h"

namespace vins::estimator {
namespace {

constexpr int64_t kT0 = 1'600'000'000'000'000'000;
constexpr int64_t kDt = 5'000'000;  // 200 Hz

ImuSample sampleAt(int64_t t_ns, double az = 9.81) {
  ImuSample s;
  s.t_ns = t_ns;
  s.acc_mps2 = Eigen::Vector3d(0.1, -0.2, az);
  s.gyr_radps = Eigen::Vector3d(0.01, 0.02, -0.03);
  return s;
}

/// Feeds @p n regular samples from @p t0; returns the stamp after the last.
int64_t feedRegular(ImuGuard* g, int64_t t0, int n) {
  for (int i = 0; i < n; ++i) EXPECT_EQ(g->check(sampleAt(t0 + i * kDt)), ImuVerdict::kAccepted);
  return t0 + n * kDt;
}

TEST(RateLimitedCounter, FirstThenOncePerPeriodOfDataTime) {
  RateLimitedCounter c(1'000'000'000);
  EXPECT_TRUE(c.tick(0));
  EXPECT_FALSE(c.tick(500'000'000));
  EXPECT_FALSE(c.tick(999'999'999));
  EXPECT_TRUE(c.tick(1'000'000'000));
  EXPECT_EQ(c.count(), 4);
  EXPECT_EQ(c.lines(), 2);
  EXPECT_EQ(c.sinceLastLine(), 0);
  EXPECT_FALSE(c.tick(1'200'000'000));
  EXPECT_EQ(c.sinceLastLine(), 1);
  // A little jitter back is not a new line; a clock that went back by more than a period is.
  EXPECT_FALSE(c.tick(900'000'000));
  EXPECT_TRUE(c.tick(-5'000'000'000));
  RateLimitedCounter every(0);
  EXPECT_TRUE(every.tick(0));
  EXPECT_TRUE(every.tick(0));
}

TEST(ImuGuard, AcceptsARegularStream) {
  ImuGuard g;
  feedRegular(&g, kT0, 400);
  EXPECT_EQ(g.counts().accepted, 400);
  EXPECT_EQ(g.counts().dropped(), 0);
  EXPECT_EQ(g.counts().gaps_bridged, 0);
  ASSERT_TRUE(g.lastAcceptedNs().has_value());
  EXPECT_EQ(*g.lastAcceptedNs(), kT0 + 399 * kDt);
}

TEST(ImuGuard, DropsNanAndInfInEveryComponent) {
  ImuGuard g;
  int64_t t = feedRegular(&g, kT0, 10);
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  int n = 0;
  for (double v : bad) {
    for (int c = 0; c < 6; ++c) {
      ImuSample s = sampleAt(t);
      (c < 3 ? s.acc_mps2 : s.gyr_radps)(c % 3) = v;
      std::string msg;
      EXPECT_EQ(g.check(s, &msg), ImuVerdict::kNonFinite) << c;
      if (n == 0) {
        EXPECT_NE(msg.find("NaN or inf"), std::string::npos) << msg;
        EXPECT_NE(msg.find("1 so far"), std::string::npos) << msg;
      } else {
        EXPECT_TRUE(msg.empty()) << "rate-limited: " << msg;
      }
      ++n;
      t += kDt;
    }
  }
  EXPECT_EQ(g.counts().non_finite, 18);
  EXPECT_EQ(g.counts().dropped(), 18);
  // The stream goes on: 18 NaN samples: 95 ms since the last accepted one, a bridged gap.
  EXPECT_EQ(g.check(sampleAt(t)), ImuVerdict::kAcceptedAfterGap);
}

TEST(ImuGuard, DropsSaturatedAndAbsurdValues) {
  ImuGuard g;
  int64_t t = feedRegular(&g, kT0, 10);
  const double g_lim = ImuGuardOptions{}.max_acc_mps2;
  const double w_lim = ImuGuardOptions{}.max_gyr_radps;
  EXPECT_NEAR(g_lim, 156.9, 0.1);
  // Just inside the limits: accepted.
  ImuSample ok = sampleAt(t);
  ok.acc_mps2.x() = -0.99 * g_lim;
  ok.gyr_radps.z() = 0.99 * w_lim;
  EXPECT_EQ(g.check(ok), ImuVerdict::kAccepted);
  t += kDt;
  ImuSample acc = sampleAt(t);
  acc.acc_mps2.y() = -1.01 * g_lim;
  std::string msg;
  EXPECT_EQ(g.check(acc, &msg), ImuVerdict::kOutOfRange);
  EXPECT_NE(msg.find("limit"), std::string::npos) << msg;
  ImuSample gyr = sampleAt(t);
  gyr.gyr_radps.x() = 1.01 * w_lim;
  EXPECT_EQ(g.check(gyr), ImuVerdict::kOutOfRange);
  ImuSample huge = sampleAt(t);
  huge.acc_mps2.z() = 1e300;
  EXPECT_EQ(g.check(huge), ImuVerdict::kOutOfRange);
  EXPECT_EQ(g.counts().out_of_range, 3);
  EXPECT_EQ(g.check(sampleAt(t)), ImuVerdict::kAccepted);
}

TEST(ImuGuard, DropsDuplicateAndOutOfOrderStamps) {
  ImuGuard g;
  const int64_t t = feedRegular(&g, kT0, 10);
  const int64_t last = t - kDt;
  std::string msg;
  EXPECT_EQ(g.check(sampleAt(last), &msg), ImuVerdict::kDuplicate);
  EXPECT_NE(msg.find("duplicate"), std::string::npos) << msg;
  EXPECT_EQ(g.check(sampleAt(last - 3 * kDt), &msg), ImuVerdict::kOutOfOrder);
  EXPECT_NE(msg.find("not after"), std::string::npos) << msg;
  EXPECT_EQ(g.check(sampleAt(last - 1)), ImuVerdict::kOutOfOrder);
  EXPECT_EQ(g.counts().duplicate, 1);
  EXPECT_EQ(g.counts().out_of_order, 2);
  // The stream goes on from the last accepted stamp.
  EXPECT_EQ(g.check(sampleAt(t)), ImuVerdict::kAccepted);
  EXPECT_EQ(*g.lastAcceptedNs(), t);
}

TEST(ImuGuard, BridgesShortGapsAndCountsThem) {
  ImuGuard g;
  int64_t t = feedRegular(&g, kT0, 10);
  // A missing sample or two (10 ms, 15 ms): plain accepted.
  t += 2 * kDt;
  EXPECT_EQ(g.check(sampleAt(t)), ImuVerdict::kAccepted);
  // 80 ms: bridged, counted, logged.
  t += 80'000'000;
  std::string msg;
  EXPECT_EQ(g.check(sampleAt(t), &msg), ImuVerdict::kAcceptedAfterGap);
  EXPECT_NE(msg.find("bridged"), std::string::npos) << msg;
  // Exactly the limit is still bridged.
  t += static_cast<int64_t>(ImuGuardOptions{}.max_bridged_gap_s * 1e9);
  EXPECT_EQ(g.check(sampleAt(t)), ImuVerdict::kAcceptedAfterGap);
  EXPECT_EQ(g.counts().gaps_bridged, 2);
  EXPECT_NEAR(g.counts().longest_bridged_gap_s, ImuGuardOptions{}.max_bridged_gap_s, 1e-9);
  EXPECT_EQ(g.counts().gap_resets, 0);
}

TEST(ImuGuard, ALongGapReinitializesAtTheSecondSampleAfterIt) {
  for (const double gap_s : {0.5, 5.0}) {
    ImuGuard g;
    int64_t t = feedRegular(&g, kT0, 10);
    const int64_t before = t - kDt;
    t = before + static_cast<int64_t>(gap_s * 1e9);
    EXPECT_EQ(g.check(sampleAt(t)), ImuVerdict::kHeldAfterGap) << gap_s;
    EXPECT_EQ(*g.lastAcceptedNs(), before) << "a held sample is not accepted yet";
    t += kDt;
    std::string msg;
    EXPECT_EQ(g.check(sampleAt(t), &msg), ImuVerdict::kRestart) << gap_s;
    EXPECT_NE(msg.find("re-initializing"), std::string::npos) << msg;
    EXPECT_EQ(g.counts().gap_resets, 1);
    EXPECT_EQ(g.counts().held_after_gap, 1);
    EXPECT_EQ(g.counts().stamp_jumps, 0);
    feedRegular(&g, t + kDt, 10);
  }
}

TEST(ImuGuard, AFarFutureStampIsAGlitchNotAGap) {
  ImuGuard g;
  const int64_t t = feedRegular(&g, kT0, 10);
  // One sample stamped 1000 s ahead, then the stream goes on.
  EXPECT_EQ(g.check(sampleAt(t + 1'000'000'000'000)), ImuVerdict::kHeldAfterGap);
  std::string msg;
  EXPECT_EQ(g.check(sampleAt(t), &msg), ImuVerdict::kAccepted);
  EXPECT_NE(msg.find("glitch"), std::string::npos) << msg;
  EXPECT_EQ(g.counts().stamp_jumps, 1);
  EXPECT_EQ(g.counts().gap_resets, 0);
  feedRegular(&g, t + kDt, 10);
  EXPECT_EQ(g.counts().dropped(), 1);
}

TEST(ImuGuard, AClockThatGoesBackForGoodIsAcceptedAfterARunOfSamples) {
  ImuGuardOptions o;
  o.clock_reset_samples = 5;
  ImuGuard g(o);
  feedRegular(&g, kT0, 50);
  // The bag starts again 10 s earlier.
  const int64_t t_new = kT0 - 10'000'000'000;
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(g.check(sampleAt(t_new + i * kDt)), ImuVerdict::kOutOfOrder) << i;
  }
  std::string msg;
  EXPECT_EQ(g.check(sampleAt(t_new + 4 * kDt), &msg), ImuVerdict::kRestart);
  EXPECT_NE(msg.find("clock went back"), std::string::npos) << msg;
  EXPECT_EQ(g.counts().clock_resets, 1);
  EXPECT_EQ(g.counts().out_of_order, 4);
  feedRegular(&g, t_new + 5 * kDt, 10);
  // Scattered old samples never add up to a clock reset.
  ImuGuard h(o);
  const int64_t t = feedRegular(&h, kT0, 50);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(h.check(sampleAt(kT0 + (20 - i) * kDt)), ImuVerdict::kOutOfOrder) << i;
  }
  EXPECT_EQ(h.counts().clock_resets, 0);
  EXPECT_EQ(h.check(sampleAt(t)), ImuVerdict::kAccepted);
}

TEST(ImuGuard, ALoopingBagLogsEachJumpBack) {
  // rosbag play --loop: the same 2 s of stamps again and again. Each jump back must show its
  // dropped-sample line, not only the first (the line's data time is the same on every loop).
  ImuGuardOptions o;
  o.clock_reset_samples = 5;
  ImuGuard g(o);
  for (int loop = 0; loop < 3; ++loop) {
    feedRegular(&g, kT0 + (loop == 0 ? 0 : 5 * kDt), loop == 0 ? 400 : 395);
    std::string msg;
    EXPECT_EQ(g.check(sampleAt(kT0), &msg), ImuVerdict::kOutOfOrder) << loop;
    EXPECT_NE(msg.find("sample dropped"), std::string::npos) << "loop " << loop << ": " << msg;
    for (int i = 1; i < 5; ++i) g.check(sampleAt(kT0 + i * kDt));  // the 5th accepts the clock
  }
  EXPECT_EQ(g.counts().clock_resets, 3);
}

TEST(ImuGuard, MessagesAreRateLimitedByDataTime) {
  ImuGuardOptions o;
  o.log_period_s = 1.0;
  ImuGuard g(o);
  int64_t t = kT0;
  int lines = 0;
  // 4 s at 200 Hz with every other sample NaN: one line per second of data.
  for (int i = 0; i < 800; ++i, t += kDt) {
    ImuSample s = sampleAt(t);
    if (i % 2 == 1) s.gyr_radps.y() = std::numeric_limits<double>::quiet_NaN();
    std::string msg;
    g.check(s, &msg);
    if (!msg.empty()) ++lines;
  }
  EXPECT_EQ(lines, 4);
  EXPECT_EQ(g.counts().non_finite, 400);
  EXPECT_EQ(g.counts().accepted, 400);
}

TEST(ImuGuard, RejectsInvalidOptions) {
  ImuGuardOptions o;
  o.max_bridged_gap_s = 0.0;
  EXPECT_THROW(ImuGuard{o}, std::invalid_argument);
  o = ImuGuardOptions{};
  o.clock_reset_samples = 1;
  EXPECT_THROW(ImuGuard{o}, std::invalid_argument);
  o = ImuGuardOptions{};
  o.max_acc_mps2 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ImuGuard{o}, std::invalid_argument);
}

// The synchronizer's restart(): no frame is integrated across the discontinuity.
TEST(MeasurementSynchronizer, RestartForgetsTheIntervalBeforeIt) {
  MeasurementSynchronizer sync;
  for (int i = 0; i <= 20; ++i) sync.addImu(sampleAt(kT0 + i * kDt));
  tracker::FeatureFrame f0;
  f0.t_ns = kT0 + 10 * kDt;
  sync.addFrame(f0);
  ASSERT_TRUE(sync.next(0.0).has_value());
  tracker::FeatureFrame in_gap;
  in_gap.t_ns = kT0 + 200 * kDt;
  sync.addFrame(in_gap);
  sync.restart();
  EXPECT_EQ(sync.pendingFrames(), 0u);
  const int64_t t1 = kT0 + 1000 * kDt;
  for (int i = 0; i <= 20; ++i) sync.addImu(sampleAt(t1 + i * kDt));
  tracker::FeatureFrame before_imu, after;
  before_imu.t_ns = t1 - kDt;
  after.t_ns = t1 + 10 * kDt;
  sync.addFrame(before_imu);
  sync.addFrame(after);
  const auto m = sync.next(0.0);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->frame.t_ns, after.t_ns);
  ASSERT_FALSE(m->imu.empty());
  EXPECT_GE(m->imu.front().t_ns, t1) << "nothing from before the restart";
  EXPECT_EQ(m->imu.back().t_ns, after.t_ns);
  EXPECT_EQ(sync.stats().frames_before_imu, 1);
  // After a restart the synchronizer takes an older clock too (a clock reset).
  sync.restart();
  sync.addImu(sampleAt(kT0));
  EXPECT_EQ(sync.stats().imu_out_of_order, 0);
}

}  // namespace
}  // namespace vins::estimator

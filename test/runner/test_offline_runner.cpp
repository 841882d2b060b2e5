// The offline runner end to end on a generated sequence: it initializes, tracks the ground
// truth, writes the original's files, is deterministic, and reports bad input clearly.
#include "vins_test/temp_dir.h"
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "vins/runner/euroc_dataset.h"
#include "vins/runner/offline_runner.h"
#include "vins/sim/io.h"
#include "vins/sim/sequence.h"
#include "vins_test/trajectory_error.h"

namespace vins::runner {
namespace {

namespace fs = std::filesystem;

std::string readAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class OfflineRunnerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(vins_test::uniqueTempPath("vins_runner_test"));
    fs::remove_all(*root_);
    sim::SequenceOptions o;
    o.preset = "short";
    o.max_duration_s = 6.0;
    o.supersampling = 1;
    sim::generateSequence(o, (*root_ / "seq").string());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static RunSummary run(const std::string& out) {
    RunnerOptions options;
    options.config_path = (*root_ / "seq" / "vins_config.yaml").string();
    options.dataset_path = (*root_ / "seq").string();
    options.out_dir = (*root_ / out).string();
    return runOffline(options);
  }
  static fs::path* root_;
};
fs::path* OfflineRunnerTest::root_ = nullptr;

TEST_F(OfflineRunnerTest, InitializesTracksAndWritesTheOriginalsFiles) {
  const RunSummary s = run("out_a");
  ASSERT_TRUE(s.initialized_at_s.has_value());
  EXPECT_LT(*s.initialized_at_s, 3.0);
  EXPECT_EQ(s.failure_resets, 0);
  EXPECT_GT(s.tracked_frames, 30);
  EXPECT_TRUE(fs::exists(*root_ / "out_a" / "summary.json"));
  const std::string json = readAll(*root_ / "out_a" / "summary.json");
  for (const char* key : {"\"frames\"", "\"initialized_at_s\"", "\"failure_resets\"", "\"td_s\"",
                          "\"R_b_c\"", "\"p_b_c\"", "\"cpu_s\"", "\"wall_s\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }

  // vins_result_no_loop.csv: t_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz, against the ground truth.
  std::map<int64_t, sim::PoseSample> gt;
  for (const auto& p : sim::readEurocGroundTruth(
           (*root_ / "seq" / "mav0" / "state_groundtruth_estimate0" / "data.csv").string())) {
    gt[p.t_ns] = p;
  }
  std::ifstream csv(*root_ / "out_a" / "vins_result_no_loop.csv");
  std::string line;
  std::vector<Eigen::Vector3d> est, truth;
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    ASSERT_EQ(line.back(), ',') << "the original's trailing comma";
    std::stringstream ss(line);
    std::string field;
    std::vector<std::string> f;
    while (std::getline(ss, field, ',')) f.push_back(field);
    ASSERT_EQ(f.size(), 11u) << line;
    EXPECT_EQ(f[0].find('.'), std::string::npos) << "integer nanoseconds";
    const int64_t t = std::stoll(f[0]);
    const Eigen::Quaterniond q(std::stod(f[4]), std::stod(f[5]), std::stod(f[6]), std::stod(f[7]));
    EXPECT_NEAR(q.norm(), 1.0, 1e-6);
    const auto it = gt.find(t);  // image stamps coincide with IMU/ground-truth stamps (td = 0)
    ASSERT_NE(it, gt.end());
    est.emplace_back(std::stod(f[1]), std::stod(f[2]), std::stod(f[3]));
    truth.push_back(it->second.p_w_b);
  }
  EXPECT_EQ(rows, s.tracked_frames);
  const double ate = vins_test::ateRmsePosYaw(est, truth);
  std::cout << "offline runner on 6 s of `short`: initialized at " << *s.initialized_at_s
            << " s, ATE (pos+yaw) " << ate << " m over " << rows << " frames, cpu "
            << s.cpu_s << " s\n";
  EXPECT_LT(ate, 0.06);
}

TEST_F(OfflineRunnerTest, IsDeterministic) {
  run("out_b");
  run("out_c");
  const std::string b = readAll(*root_ / "out_b" / "vins_result_no_loop.csv");
  EXPECT_FALSE(b.empty());
  EXPECT_EQ(b, readAll(*root_ / "out_c" / "vins_result_no_loop.csv"));
}

TEST_F(OfflineRunnerTest, BadInputIsAClearErrorOrACountedSkip) {
  RunnerOptions options;
  options.config_path = (*root_ / "seq" / "vins_config.yaml").string();
  options.dataset_path = (*root_ / "nothing_here").string();
  options.out_dir = (*root_ / "out_bad").string();
  try {
    runOffline(options);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cam0/data.csv"), std::string::npos) << e.what();
  }
  // NaN and garbled IMU rows are skipped and counted.
  const fs::path bad = *root_ / "bad_imu";
  fs::create_directories(bad / "mav0" / "cam0");
  fs::create_directories(bad / "mav0" / "imu0");
  std::ofstream(bad / "mav0" / "cam0" / "data.csv") << "#timestamp [ns],filename\n100,100.png\n";
  std::ofstream(bad / "mav0" / "imu0" / "data.csv")
      << "#t,w,w,w,a,a,a\n100,0,0,0,0,0,9.8\n105,nan,0,0,0,0,9.8\n110,0,0,0,0,0\n115,0,0,0,0,0,9.8\n";
  const EurocDataset d = EurocDataset::load(bad.string());
  EXPECT_EQ(d.imu.size(), 2u);
  EXPECT_EQ(d.skipped_imu_rows, 2);
}

}  // namespace
}  // namespace vins::runner

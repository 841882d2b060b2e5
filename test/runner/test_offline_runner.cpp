// The offline runner end to end on a generated sequence: it initializes, tracks the ground
// truth, writes the original's files, is deterministic, and reports bad input clearly.
#include "vins_test/temp_dir.h"
#include <gtest/gtest.h>

#include <opencv2/core/utility.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core/utility.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "vins/runner/euroc_dataset.h"
#include "vins/pose_graph/map_io.h"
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
  static RunSummary run(const std::string& out, int opencv_threads = 1) {
    RunnerOptions options;
    options.opencv_threads = opencv_threads;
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
  // initialization.json: one initialization with both windows (scripts/vins_init_report.py).
  const std::string init = readAll(*root_ / "out_a" / "initialization.json");
  for (const char* key : {"\"vins-initialization-1\"", "\"index\": 1", "\"tries\"", "\"scale\"",
                          "\"aligned\"", "\"optimized\"", "\"q_wxyz\""}) {
    EXPECT_NE(init.find(key), std::string::npos) << key;
  }
  EXPECT_EQ(init.find("\"index\": 2"), std::string::npos);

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

  // The generated config has loop_closure 1: the pose graph ran on the keyframes and rewrote
  // vins_result_loop.csv (t_ns,px,py,pz,qw,qx,qy,qz, per keyframe, increasing stamps).
  EXPECT_GT(s.loop_keyframes, 10);
  std::ifstream loop_csv(*root_ / "out_a" / "vins_result_loop.csv");
  ASSERT_TRUE(loop_csv.good());
  int loop_rows = 0;
  int64_t last_t = 0;
  for (std::string line; std::getline(loop_csv, line);) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) f.push_back(cell);
    ASSERT_GE(f.size(), 8u) << line;
    const int64_t t = std::stoll(f[0]);
    EXPECT_GT(t, last_t);
    last_t = t;
    ASSERT_NE(gt.find(t), gt.end());
    const Eigen::Quaterniond q(std::stod(f[4]), std::stod(f[5]), std::stod(f[6]), std::stod(f[7]));
    EXPECT_NEAR(q.norm(), 1.0, 1e-6);
    ++loop_rows;
  }
  EXPECT_EQ(loop_rows, s.loop_keyframes);
  EXPECT_NE(json.find("\"loop_closure\""), std::string::npos);
}

TEST_F(OfflineRunnerTest, IsDeterministic) {
  const int threads_before = cv::getNumThreads();
  run("out_b");
  EXPECT_EQ(cv::getNumThreads(), threads_before);  // the run's setting is undone
  run("out_c", /*opencv_threads=*/0);              // OpenCV's own pool: the same bytes
  EXPECT_EQ(cv::getNumThreads(), threads_before);
  const std::string b = readAll(*root_ / "out_b" / "vins_result_no_loop.csv");
  EXPECT_FALSE(b.empty());
  EXPECT_EQ(b, readAll(*root_ / "out_c" / "vins_result_no_loop.csv"));
  const std::string lb = readAll(*root_ / "out_b" / "vins_result_loop.csv");
  EXPECT_FALSE(lb.empty());
  EXPECT_EQ(lb, readAll(*root_ / "out_c" / "vins_result_loop.csv"));
}

// The config with @p edits (key -> value) replacing its lines, next to the original (so that
// relative paths resolve the same).
fs::path editedConfig(const fs::path& config, const std::map<std::string, std::string>& edits,
                      const std::string& name) {
  std::istringstream in(readAll(config));
  std::ostringstream out;
  for (std::string line; std::getline(in, line);) {
    for (const auto& [key, value] : edits) {
      if (line.rfind(key + ":", 0) == 0) line = key + ": " + value;
    }
    out << line << "\n";
  }
  const fs::path path = config.parent_path() / name;
  std::ofstream(path) << out.str();
  return path;
}

// --save-map writes the pose graph to pose_graph_save_path; load_previous_pose_graph 1 loads it
// before the run (its keyframes first in vins_result_loop.csv), and a second pass over the same
// images closes loops to it.
TEST_F(OfflineRunnerTest, SavesAndLoadsThePoseGraphMap) {
  const fs::path seq = *root_ / "seq";
  const fs::path map_dir = *root_ / "map";
  const fs::path save_config =
      editedConfig(seq / "vins_config.yaml", {{"pose_graph_save_path", "\"../map/\""}},
                   "save_config.yaml");
  RunnerOptions options;
  options.config_path = save_config.string();
  options.dataset_path = seq.string();
  options.out_dir = (*root_ / "out_save").string();
  options.save_map = true;
  const RunSummary saved = runOffline(options);
  ASSERT_TRUE(pose_graph::mapExists(map_dir.string()));
  EXPECT_GT(saved.map_keyframes_saved, 10);
  EXPECT_EQ(saved.map_keyframes_saved, saved.loop_keyframes);
  EXPECT_EQ(saved.map_keyframes_loaded, 0);

  options.config_path =
      editedConfig(save_config, {{"load_previous_pose_graph", "1"}}, "load_config.yaml").string();
  options.out_dir = (*root_ / "out_load").string();
  options.save_map = false;
  const RunSummary loaded = runOffline(options);
  EXPECT_EQ(loaded.map_keyframes_loaded, saved.map_keyframes_saved);
  EXPECT_GT(loaded.loops_to_map, 0);
  EXPECT_LE(loaded.loops_to_map, loaded.loops);
  std::istringstream loop_csv(readAll(*root_ / "out_load" / "vins_result_loop.csv"));
  int64_t rows = 0;
  for (std::string line; std::getline(loop_csv, line);) ++rows;
  EXPECT_EQ(rows, loaded.map_keyframes_loaded + loaded.loop_keyframes);
  const std::string json = readAll(*root_ / "out_load" / "summary.json");
  EXPECT_NE(json.find("\"map_keyframes_loaded\": " + std::to_string(loaded.map_keyframes_loaded)),
            std::string::npos);
  EXPECT_NE(json.find("\"loops_to_map\": "), std::string::npos);
  std::cout << "map: " << saved.map_keyframes_saved << " keyframes saved, "
            << loaded.loops_to_map << " loops to them in a second pass\n";

  // No map where the config points: a new one, as the node does.
  options.config_path = editedConfig(seq / "vins_config.yaml",
                                     {{"load_previous_pose_graph", "1"},
                                      {"pose_graph_save_path", "\"../no_map/\""}},
                                     "no_map_config.yaml")
                            .string();
  options.out_dir = (*root_ / "out_no_map").string();
  EXPECT_EQ(runOffline(options).map_keyframes_loaded, 0);

  // --save-map without loop closure is refused up front.
  options.config_path =
      editedConfig(seq / "vins_config.yaml", {{"loop_closure", "0"}}, "no_loop_config.yaml")
          .string();
  options.save_map = true;
  EXPECT_THROW(runOffline(options), std::runtime_error);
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
  // Garbled IMU rows are skipped and counted; NaN rows are kept for the ImuGuard (test/faults).
  const fs::path bad = *root_ / "bad_imu";
  fs::create_directories(bad / "mav0" / "cam0");
  fs::create_directories(bad / "mav0" / "imu0");
  std::ofstream(bad / "mav0" / "cam0" / "data.csv") << "#timestamp [ns],filename\n100,100.png\n";
  std::ofstream(bad / "mav0" / "imu0" / "data.csv")
      << "#t,w,w,w,a,a,a\n100,0,0,0,0,0,9.8\n105,nan,0,0,0,0,9.8\n110,0,0,0,0,0\n115,0,0,0,0,0,9.8\n";
  const EurocDataset d = EurocDataset::load(bad.string());
  ASSERT_EQ(d.imu.size(), 3u);
  EXPECT_TRUE(std::isnan(d.imu[1].gyr_radps.x()));
  EXPECT_EQ(d.skipped_imu_rows, 1);
}

}  // namespace
}  // namespace vins::runner

// Faults injected into one generated sequence, run through the offline runner: every case must
// finish without a crash, count the fault in summary.json, and either stay accurate (ATE against
// the ground truth bounded) or report a re-initialization and be accurate again after it.
//
// The sequence (10 s of `short`, 201 images) is generated once per ctest run by the fixture test
// faults_generate_sequence into VINS_FAULT_SEQ_DIR; each case builds its variant beside it (the
// unchanged image files as symlinks) and runs vins_run's runOffline() on it. Run by hand, the
// binary generates the sequence itself when it is missing.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "vins/runner/offline_runner.h"
#include "vins/sim/io.h"
#include "vins/sim/sequence.h"
#include "vins_test/temp_dir.h"
#include "vins_test/trajectory_error.h"

namespace vins::runner {
namespace {

namespace fs = std::filesystem;

/// ATE bound of an unharmed run: the fault-free run gives about 0.02 m (pos+yaw aligned).
constexpr double kMaxAte = 0.08;
/// After a re-initialization the new segment is aligned on its own and is shorter.
constexpr double kMaxAteAfterRestart = 0.15;

const fs::path kSeqDir = VINS_FAULT_SEQ_DIR;

std::string readAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> readLines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

void writeLines(const fs::path& p, const std::vector<std::string>& lines) {
  std::ofstream out(p);
  for (const std::string& l : lines) out << l << "\n";
}

int64_t stampOf(const std::string& csv_row) {
  return std::stoll(csv_row.substr(0, csv_row.find(',')));
}

/// The integer value of "key": N in summary.json (-1 when absent): inside the (flat) object
/// @p object when given, else at the top level.
int64_t jsonInt(const std::string& json, const std::string& key, const std::string& object = "") {
  std::string text = json;
  if (!object.empty()) {
    const auto b = json.find("\"" + object + "\": {");
    if (b == std::string::npos) return -1;
    text = json.substr(b, json.find('}', b) - b);
  }
  const std::regex re("[{,\n] *\"" + key + "\": (-?[0-9]+)");
  std::smatch m;
  if (!std::regex_search(text, m, re)) return -1;
  return std::stoll(m[1].str());
}
int64_t dropped(const std::string& json, const std::string& key) {
  return jsonInt(json, key, "dropped");
}
int64_t imuGaps(const std::string& json, const std::string& key) {
  return jsonInt(json, key, "imu_gaps");
}

/// One variant of the sequence: its folder, its IMU and image rows (headers kept apart), and
/// the image files to write instead of the originals' symlinks.
struct Variant {
  std::string name;
  std::string imu_header, cam_header;
  std::vector<std::string> imu_rows, cam_rows;
  std::map<std::string, std::function<void(const fs::path&)>> image_files;  ///< file name -> writer
  std::vector<std::string> missing_files;
  std::vector<std::pair<std::string, std::string>> config_edits;  ///< regex -> replacement
};

struct RunResult {
  RunSummary summary;
  std::string json;
  std::vector<int64_t> t_ns;  ///< result rows
  std::vector<Eigen::Vector3d> est, truth;
};

class FaultInjectionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::exists(kSeqDir / "vins_config.yaml")) {  // run by hand, not through ctest
      sim::SequenceOptions o;
      o.preset = "short";
      o.max_duration_s = 10.0;
      o.supersampling = 1;
      sim::generateSequence(o, kSeqDir.string());
    }
    for (const auto& p : sim::readEurocGroundTruth(
             (kSeqDir / "mav0" / "state_groundtruth_estimate0" / "data.csv").string())) {
      gt_[p.t_ns] = p.p_w_b;
    }
    t0_ns_ = gt_.begin()->first;
  }

  void SetUp() override {
    work_ =
        vins_test::uniqueTempPath(std::string("vins_faults_") +
                                  ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(work_);
    fs::create_directories(work_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);
  }

  static Variant original(const std::string& name) {
    Variant v;
    v.name = name;
    std::vector<std::string> imu = readLines(kSeqDir / "mav0" / "imu0" / "data.csv");
    std::vector<std::string> cam = readLines(kSeqDir / "mav0" / "cam0" / "data.csv");
    v.imu_header = imu.front();
    v.cam_header = cam.front();
    v.imu_rows.assign(imu.begin() + 1, imu.end());
    v.cam_rows.assign(cam.begin() + 1, cam.end());
    return v;
  }

  /// Index of the first IMU row at or after @p t_s seconds into the sequence.
  static std::size_t imuRowAt(const Variant& v, double t_s) {
    for (std::size_t i = 0; i < v.imu_rows.size(); ++i) {
      if (stampOf(v.imu_rows[i]) - t0_ns_ >= static_cast<int64_t>(std::llround(t_s * 1e9)))
        return i;
    }
    return v.imu_rows.size();
  }

  /// Removes the IMU rows strictly inside (t_s, t_s + length_s).
  static void cutImu(Variant* v, double t_s, double length_s) {
    const int64_t a = t0_ns_ + static_cast<int64_t>(std::llround(t_s * 1e9));
    const int64_t b = t0_ns_ + static_cast<int64_t>(std::llround((t_s + length_s) * 1e9));
    std::vector<std::string> kept;
    for (const std::string& r : v->imu_rows) {
      const int64_t t = stampOf(r);
      if (t <= a || t >= b) kept.push_back(r);
    }
    v->imu_rows = kept;
  }

  static std::string imageFile(const Variant& v, std::size_t k) {
    return v.cam_rows[k].substr(v.cam_rows[k].find(',') + 1);
  }

  /// Writes the variant and runs the runner on it.
  RunResult run(const Variant& v) {
    const fs::path dir = work_ / v.name;
    fs::create_directories(dir / "mav0" / "imu0");
    fs::create_directories(dir / "mav0" / "cam0" / "data");
    std::string config = readAll(kSeqDir / "vins_config.yaml");
    for (const auto& [re, replacement] : v.config_edits) {
      const std::string edited = std::regex_replace(config, std::regex(re), replacement);
      EXPECT_NE(edited, config) << re;
      config = edited;
    }
    std::ofstream(dir / "vins_config.yaml") << config;
    std::vector<std::string> imu{v.imu_header}, cam{v.cam_header};
    imu.insert(imu.end(), v.imu_rows.begin(), v.imu_rows.end());
    cam.insert(cam.end(), v.cam_rows.begin(), v.cam_rows.end());
    writeLines(dir / "mav0" / "imu0" / "data.csv", imu);
    writeLines(dir / "mav0" / "cam0" / "data.csv", cam);
    for (const auto& entry : fs::directory_iterator(kSeqDir / "mav0" / "cam0" / "data")) {
      const std::string name = entry.path().filename().string();
      if (v.image_files.count(name) || std::find(v.missing_files.begin(), v.missing_files.end(),
                                                 name) != v.missing_files.end()) {
        continue;
      }
      fs::create_symlink(fs::absolute(entry.path()), dir / "mav0" / "cam0" / "data" / name);
    }
    for (const auto& [name, write] : v.image_files) write(dir / "mav0" / "cam0" / "data" / name);

    RunnerOptions options;
    options.config_path = (dir / "vins_config.yaml").string();
    options.dataset_path = dir.string();
    options.out_dir = (dir / "out").string();
    RunResult r;
    r.summary = runOffline(options);
    r.json = readAll(dir / "out" / "summary.json");
    for (const std::string& row : readLines(dir / "out" / "vins_result_no_loop.csv")) {
      std::stringstream ss(row);
      std::string f;
      std::vector<double> x;
      std::getline(ss, f, ',');
      const int64_t t = std::stoll(f);
      while (std::getline(ss, f, ',') && x.size() < 3) x.push_back(std::stod(f));
      const auto it = gt_.find(t);
      EXPECT_NE(it, gt_.end()) << "result stamp " << t << " is not an image stamp";
      if (it == gt_.end() || x.size() < 3) continue;
      EXPECT_TRUE(std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2])) << row;
      r.t_ns.push_back(t);
      r.est.emplace_back(x[0], x[1], x[2]);
      r.truth.push_back(it->second);
    }
    return r;
  }

  /// ATE over the result rows within [from_s, to_s] seconds into the sequence.
  static double ate(const RunResult& r, double from_s = -1e9, double to_s = 1e9,
                    int* rows = nullptr) {
    std::vector<Eigen::Vector3d> e, g;
    for (std::size_t i = 0; i < r.t_ns.size(); ++i) {
      const double t = 1e-9 * static_cast<double>(r.t_ns[i] - t0_ns_);
      if (t < from_s || t > to_s) continue;
      e.push_back(r.est[i]);
      g.push_back(r.truth[i]);
    }
    if (rows != nullptr) *rows = static_cast<int>(e.size());
    return vins_test::ateRmsePosYaw(e, g);
  }

  /// One line for the fault table (docs/faults.md).
  static void report(const std::string& fault, const std::string& what) {
    std::cout << "FAULT | " << fault << " | " << what << "\n";
  }

  /// The checks every case shares: the run is not harmed beyond @p max_ate and nothing else was
  /// dropped or reset.
  static void expectUnharmed(const RunResult& r, double max_ate = kMaxAte) {
    EXPECT_EQ(r.summary.failure_resets, 0);
    EXPECT_EQ(r.summary.input.imu_restarts, 0);
    EXPECT_GT(r.summary.tracked_frames, 70);
    EXPECT_LT(ate(r), max_ate);
  }

  /// A long gap: the runner re-initializes after it, integrates nothing across it, and both
  /// segments are accurate on their own.
  static void expectRestartAfterGap(const RunResult& r, double gap_from_s, double gap_s,
                                    int min_rows_after) {
    EXPECT_EQ(imuGaps(r.json, "resets"), 1);
    EXPECT_EQ(jsonInt(r.json, "imu_restarts"), 1);
    EXPECT_EQ(dropped(r.json, "imu_held_after_gap"), 1);
    EXPECT_EQ(r.summary.input.imu_restarts, 1);
    EXPECT_EQ(r.summary.failure_resets, 0);
    EXPECT_GT(dropped(r.json, "frames_in_imu_gap"), 0);
    int before = 0, after = 0;
    const double ate_before = ate(r, -1.0, gap_from_s, &before);
    const double ate_after = ate(r, gap_from_s + gap_s, 1e9, &after);
    EXPECT_GT(before, 5);
    EXPECT_GE(after, min_rows_after) << "no re-initialization after the gap";
    EXPECT_LT(ate_before, kMaxAte);
    EXPECT_LT(ate_after, kMaxAteAfterRestart);
    for (int64_t t : r.t_ns) {  // nothing was integrated across the gap
      const double s = 1e-9 * static_cast<double>(t - t0_ns_);
      EXPECT_FALSE(s > gap_from_s + 0.06 && s < gap_from_s + gap_s) << "a row at " << s << " s";
    }
  }

  static std::map<int64_t, Eigen::Vector3d> gt_;
  static int64_t t0_ns_;
  fs::path work_;
};
std::map<int64_t, Eigen::Vector3d> FaultInjectionTest::gt_;
int64_t FaultInjectionTest::t0_ns_ = 0;

TEST_F(FaultInjectionTest, NoFaultBaseline) {
  const RunResult r = run(original("baseline"));
  expectUnharmed(r);
  EXPECT_EQ(dropped(r.json, "imu_non_finite"), 0);
  EXPECT_EQ(r.summary.input.imu.dropped(), 0);
  EXPECT_EQ(r.summary.input.image.dropped(), 0);
  report("none (baseline)", "ATE " + std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, ImuNanInfAndAbsurdRows) {
  Variant v = original("imu_values");
  // 10 single NaN/inf rows, a burst of 20 NaN rows (100 ms), 5 saturated rows (200 m/s^2,
  // 50 rad/s) and one absurd (1e308).
  const char* bad[] = {"nan", "inf", "-inf", "NaN", "nan"};
  for (int i = 0; i < 10; ++i) {
    std::string& row = v.imu_rows[imuRowAt(v, 1.3 + 0.7 * i)];
    row = row.substr(0, row.find(',')) + ",0.1," + bad[i % 5] + ",0.2,0.0,0.0,9.8";
  }
  const std::size_t burst = imuRowAt(v, 4.0);
  for (std::size_t i = burst; i < burst + 20; ++i) {
    v.imu_rows[i] = v.imu_rows[i].substr(0, v.imu_rows[i].find(',')) + ",nan,nan,nan,nan,nan,nan";
  }
  for (int i = 0; i < 5; ++i) {
    std::string& row = v.imu_rows[imuRowAt(v, 2.1 + 1.1 * i)];
    row = row.substr(0, row.find(',')) + (i % 2 ? ",0,0,50,0,0,9.8" : ",0,0,0,200,0,9.8");
  }
  std::string& absurd = v.imu_rows[imuRowAt(v, 8.3)];
  absurd = absurd.substr(0, absurd.find(',')) + ",0,0,0,0,0,1e308";
  const RunResult r = run(v);
  EXPECT_EQ(dropped(r.json, "imu_non_finite"), 30);
  EXPECT_EQ(dropped(r.json, "imu_out_of_range"), 6);
  EXPECT_EQ(imuGaps(r.json, "bridged"), 1) << "the 100 ms burst";
  expectUnharmed(r);
  report("IMU: 30 NaN/inf rows (one 100 ms burst), 6 saturated/absurd rows",
         "dropped and counted (imu_non_finite 30, imu_out_of_range 6), burst bridged; ATE " +
             std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, ImuOutOfOrderDuplicateAndGlitchedStamps) {
  Variant v = original("imu_stamps");
  // 8 swapped pairs (the second of each comes too late: out of order), 8 repeated rows
  // (duplicates), one row stamped 1000 s ahead (a glitch, not a gap) and a 0.2 s gap (bridged).
  for (int i = 0; i < 8; ++i) {
    const std::size_t k = imuRowAt(v, 1.2 + 1.0 * i);
    std::swap(v.imu_rows[k], v.imu_rows[k + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    const std::size_t k = imuRowAt(v, 1.7 + 1.0 * i);
    v.imu_rows.insert(v.imu_rows.begin() + static_cast<long>(k) + 1, v.imu_rows[k]);
  }
  {
    const std::size_t k = imuRowAt(v, 6.3);
    std::string& row = v.imu_rows[k];
    row = std::to_string(stampOf(row) + 1'000'000'000'000) + row.substr(row.find(','));
  }
  cutImu(&v, 3.4, 0.2);
  const RunResult r = run(v);
  EXPECT_EQ(dropped(r.json, "imu_out_of_order"), 8);
  EXPECT_EQ(dropped(r.json, "imu_duplicate"), 8);
  EXPECT_EQ(imuGaps(r.json, "stamp_jumps"), 1);
  EXPECT_EQ(dropped(r.json, "imu_held_after_gap"), 1);
  EXPECT_EQ(imuGaps(r.json, "bridged"), 1);
  EXPECT_EQ(imuGaps(r.json, "resets"), 0);
  expectUnharmed(r);
  report("IMU: 8 out-of-order rows, 8 duplicate rows, 1 stamp 1000 s ahead, a 0.2 s gap",
         "dropped and counted (imu_out_of_order 8, imu_duplicate 8, stamp_jumps 1), gap bridged; "
         "ATE " +
             std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, ImuGapOfHalfASecondReinitializes) {
  Variant v = original("imu_gap_0_5");
  cutImu(&v, 3.0, 0.5);
  const RunResult r = run(v);
  expectRestartAfterGap(r, 3.0, 0.5, 30);
  int before = 0, after = 0;
  const double a = ate(r, -1.0, 3.0, &before), b = ate(r, 3.5, 1e9, &after);
  report("IMU: 0.5 s gap at 3.0 s (over max_bridged_gap_s 0.25)",
         "re-initialized after it (imu_restarts 1), " +
             std::to_string(r.summary.input.frames_in_imu_gap) +
             " frames in the gap dropped; ATE " + std::to_string(a) + " m before (" +
             std::to_string(before) + " rows), " + std::to_string(b) + " m after (" +
             std::to_string(after) + " rows)");
}

TEST_F(FaultInjectionTest, ImuGapOfFiveSecondsReinitializes) {
  Variant v = original("imu_gap_5");
  cutImu(&v, 2.0, 5.0);
  const RunResult r = run(v);
  expectRestartAfterGap(r, 2.0, 5.0, 8);
  int before = 0, after = 0;
  const double a = ate(r, -1.0, 2.0, &before), b = ate(r, 7.0, 1e9, &after);
  report("IMU: 5 s gap at 2.0 s", "re-initialized after it (imu_restarts 1), " +
                                      std::to_string(r.summary.input.frames_in_imu_gap) +
                                      " frames in the gap dropped; ATE " + std::to_string(a) +
                                      " m before (" + std::to_string(before) + " rows), " +
                                      std::to_string(b) + " m after (" + std::to_string(after) +
                                      " rows)");
}

/// Image faults at three places (images 40, 90, 140: 2, 4.5 and 7 s).
constexpr std::size_t kFaultImages[] = {40, 90, 140};

TEST_F(FaultInjectionTest, CorruptPngFiles) {
  Variant v = original("image_corrupt");
  for (std::size_t k : kFaultImages) {
    const fs::path src = kSeqDir / "mav0" / "cam0" / "data" / imageFile(v, k);
    v.image_files[imageFile(v, k)] = [src](const fs::path& dst) {
      const std::string bytes = readAll(src);
      std::ofstream(dst, std::ios::binary) << bytes.substr(0, bytes.size() / 3);  // truncated
    };
  }
  // One more that is not a PNG at all.
  v.image_files[imageFile(v, 60)] = [](const fs::path& dst) { std::ofstream(dst) << "not a png"; };
  const RunResult r = run(v);
  EXPECT_EQ(dropped(r.json, "image_unreadable"), 4);
  EXPECT_EQ(r.summary.images, 201);
  expectUnharmed(r);
  report("image: 3 truncated PNGs + 1 text file named .png",
         "skipped and counted (image_unreadable 4); ATE " + std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, MissingImageFiles) {
  Variant v = original("image_missing");
  for (std::size_t k : kFaultImages) v.missing_files.push_back(imageFile(v, k));
  const RunResult r = run(v);
  EXPECT_EQ(dropped(r.json, "image_missing"), 3);
  expectUnharmed(r);
  report("image: 3 files listed in data.csv but missing",
         "skipped and counted (image_missing 3); ATE " + std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, BlackAndWhiteImages) {
  Variant v = original("image_uniform");
  int n = 0;
  for (std::size_t k : kFaultImages) {
    const int value = n++ == 1 ? 255 : 0;
    v.image_files[imageFile(v, k)] = [value](const fs::path& dst) {
      cv::imwrite(dst.string(), cv::Mat(480, 752, CV_8UC1, cv::Scalar(value)));
    };
  }
  const RunResult r = run(v);
  EXPECT_EQ(dropped(r.json, "image_uniform"), 3);
  expectUnharmed(r);
  report("image: 2 all-black and 1 all-white images",
         "dropped and counted (image_uniform 3); ATE " + std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, FrozenImages) {
  Variant v = original("image_frozen");
  // Image k is image k-1 again (new stamp, same bytes); at 140 twice in a row.
  for (std::size_t k : {std::size_t{40}, std::size_t{90}, std::size_t{140}, std::size_t{141}}) {
    const std::size_t from = k == 141 ? 139 : k - 1;
    const fs::path src = kSeqDir / "mav0" / "cam0" / "data" / imageFile(v, from);
    v.image_files[imageFile(v, k)] = [src](const fs::path& dst) { fs::copy_file(src, dst); };
  }
  const RunResult r = run(v);
  EXPECT_EQ(dropped(r.json, "image_frozen"), 4);
  expectUnharmed(r);
  report("image: 4 repeated (frozen) images, two of them in a row",
         "dropped and counted (image_frozen 4); ATE " + std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, BackwardAndDuplicateImageStamps) {
  Variant v = original("image_stamps");
  const auto setStamp = [&v](std::size_t k, std::size_t from) {
    v.cam_rows[k] = std::to_string(stampOf(v.cam_rows[from])) + "," + imageFile(v, k);
  };
  for (std::size_t k : kFaultImages) setStamp(k, k - 3);  // backwards by 150 ms
  setStamp(65, 64);                                       // duplicates
  setStamp(115, 114);
  const RunResult r = run(v);
  EXPECT_EQ(dropped(r.json, "image_out_of_order"), 3);
  EXPECT_EQ(dropped(r.json, "image_duplicate_stamp"), 2);
  EXPECT_EQ(r.summary.restarts, 0) << "a single backward stamp must not restart the tracker";
  expectUnharmed(r);
  report("image: 3 stamps 150 ms backwards, 2 duplicate stamps",
         "dropped and counted (image_out_of_order 3, image_duplicate_stamp 2), no restart; ATE " +
             std::to_string(ate(r)) + " m");
}

TEST_F(FaultInjectionTest, ImageSizeDisagreeingWithTheConfig) {
  // The config says 640 wide; the images are 752: every image is dropped at the guard, the run
  // ends normally with nothing tracked.
  Variant v = original("image_size");
  v.config_edits.emplace_back("image_width: 752", "image_width: 640");
  ::testing::internal::CaptureStderr();
  const RunResult r = run(v);
  const std::string log = ::testing::internal::GetCapturedStderr();
  // Logged at the first image, naming both sizes, then rate-limited (5 s of data per line).
  const std::string first = "image at " + std::to_string(t0_ns_ / 1'000'000'000) + ".000000 s";
  EXPECT_NE(log.find(first + " dropped: the image is 752x480 but the config's image_width x "
                             "image_height is 640x480 (1 so far)"),
            std::string::npos)
      << log;
  const auto lines = std::count(log.begin(), log.end(), '\n');
  EXPECT_GE(lines, 2);
  EXPECT_LE(lines, 3) << log;
  EXPECT_EQ(dropped(r.json, "image_wrong_size"), 201);
  EXPECT_EQ(r.summary.frames, 0);
  EXPECT_EQ(r.summary.tracked_frames, 0);
  report("config: image_width 640 for 752-wide images",
         "every image dropped and counted (image_wrong_size 201), logged at the first image; no "
         "output, no crash");
}

}  // namespace
}  // namespace vins::runner

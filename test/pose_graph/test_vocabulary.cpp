// Vocabulary: training on rendered images, structure, file round trip, load errors, score,
// self-retrieval and retrieval of a nearby view along a trajectory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "pose_graph_test_helpers.h"
#include "vins/pose_graph/keyframe_database.h"
#include "vins/pose_graph/keyframe_features.h"
#include "vins/pose_graph/vocabulary.h"

namespace vins::pose_graph {
namespace {

namespace fs = std::filesystem;

using TinySet = vins_pg_test::TinyVocabulary;
const TinySet& tinySet() { return vins_pg_test::tinyVocabulary(); }
std::vector<BriefDescriptor> describe(const cv::Mat& img) {
  return vins_pg_test::describeImage(img);
}

fs::path tempFile(const std::string& name) {
  return fs::temp_directory_path() / ("vins_pg_test_" + std::to_string(::getpid()) + "_" + name);
}

TEST(Vocabulary, TrainedTreeIsWellFormedAndDeterministic) {
  const TinySet& s = tinySet();
  const Vocabulary& voc = *s.voc;
  EXPECT_EQ(voc.branching(), 10);
  EXPECT_EQ(voc.levels(), 3);
  EXPECT_EQ(voc.numTrainingImages(), 20u);
  EXPECT_LE(voc.numNodes(), 1u + 10u + 100u + 1000u);
  EXPECT_GT(voc.numWords(), 500u);  // ~13000 descriptors: the third level is nearly full
  size_t leaves = 0;
  for (const auto& n : voc.nodes()) {
    EXPECT_LE(n.num_children, 10u);
    EXPECT_LE(n.depth, 3u);
    if (n.num_children == 0) {
      ++leaves;
      EXPECT_GE(n.weight, 0.0f);
      EXPECT_LE(n.weight, std::log(20.0f) + 1e-5f);
    } else {
      EXPECT_EQ(n.weight, 0.0f);
    }
  }
  EXPECT_EQ(leaves, voc.numWords());
  VocabularyParams p;
  p.levels = 3;
  EXPECT_TRUE(Vocabulary::train(s.images, p) == voc) << "training must be deterministic";
  p.seed = 2;
  EXPECT_FALSE(Vocabulary::train(s.images, p) == voc) << "the seed should matter";
}

TEST(Vocabulary, SaveLoadRoundTrip) {
  const Vocabulary& voc = *tinySet().voc;
  const fs::path path = tempFile("roundtrip.bin");
  voc.save(path.string());
  EXPECT_EQ(fs::file_size(path), 40u + 40u * voc.numNodes() + 8u);
  const Vocabulary loaded = Vocabulary::load(path.string());
  fs::remove(path);
  EXPECT_TRUE(loaded == voc);
  for (size_t i = 0; i < voc.numNodes(); ++i) {
    EXPECT_EQ(loaded.nodes()[i].first_child, voc.nodes()[i].first_child);
    EXPECT_EQ(loaded.nodes()[i].word, voc.nodes()[i].word);
  }
  BowVector a, b;
  voc.transform(tinySet().images[3], &a);
  loaded.transform(tinySet().images[3], &b);
  EXPECT_EQ(a, b);
}

TEST(Vocabulary, LoadGivesClearErrors) {
  const Vocabulary& voc = *tinySet().voc;
  auto expectError = [](const fs::path& path, const std::string& fragment) {
    try {
      Vocabulary::load(path.string());
      ADD_FAILURE() << "no error for " << path;
    } catch (const VocabularyError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path.string()), std::string::npos) << what;
      EXPECT_NE(what.find(fragment), std::string::npos) << what;
    }
  };
  expectError(tempFile("does_not_exist.bin"), "cannot be opened");

  const fs::path good = tempFile("good.bin");
  voc.save(good.string());
  std::vector<char> bytes(fs::file_size(good));
  std::ifstream(good, std::ios::binary)
      .read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  fs::remove(good);
  auto writeVariant = [](const fs::path& path, const std::vector<char>& data) {
    std::ofstream(path, std::ios::binary)
        .write(data.data(), static_cast<std::streamsize>(data.size()));
  };
  const fs::path bad = tempFile("bad.bin");
  writeVariant(bad, {});
  expectError(bad, "too short");
  std::vector<char> v = bytes;
  v.resize(v.size() / 2);
  writeVariant(bad, v);
  expectError(bad, "truncated");
  v = bytes;
  v[v.size() / 2] ^= 0x10;
  writeVariant(bad, v);
  expectError(bad, "checksum");
  v = bytes;
  v[0] = 'X';
  writeVariant(bad, v);
  expectError(bad, "bad magic");
  v = bytes;
  v[8] = 9;  // version
  writeVariant(bad, v);
  expectError(bad, "version");
  writeVariant(bad, std::vector<char>(4096, 'a'));  // e.g. a text vocabulary
  expectError(bad, "bad magic");
  fs::remove(bad);
}

TEST(Vocabulary, ScoreIsTheL1Score) {
  const TinySet& s = tinySet();
  BowVector a, b;
  s.voc->transform(s.images[0], &a);
  s.voc->transform(s.images[1], &b);
  ASSERT_FALSE(a.empty());
  double sum = 0.0;
  for (const auto& e : a) sum += e.second;
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_NEAR(Vocabulary::score(a, a), 1.0, 1e-5);
  EXPECT_EQ(Vocabulary::score(a, BowVector{}), 0.0);
  EXPECT_DOUBLE_EQ(Vocabulary::score(a, b), Vocabulary::score(b, a));
  // 1 - 0.5 |a - b|_1 computed densely.
  std::vector<double> da(s.voc->numWords(), 0.0), db(s.voc->numWords(), 0.0);
  for (const auto& e : a) da[e.first] = e.second;
  for (const auto& e : b) db[e.first] = e.second;
  double l1 = 0.0;
  for (size_t i = 0; i < da.size(); ++i) l1 += std::abs(da[i] - db[i]);
  EXPECT_NEAR(Vocabulary::score(a, b), 1.0 - 0.5 * l1, 1e-5);
  EXPECT_LT(Vocabulary::score(a, b), 0.5);  // two random views
}

TEST(Vocabulary, SelfRetrievalRanksEachImageFirst) {
  const TinySet& s = tinySet();
  KeyframeDatabase db(s.voc);
  for (size_t i = 0; i < s.images.size(); ++i) db.add(static_cast<int>(i), s.images[i]);
  for (size_t i = 0; i < s.images.size(); ++i) {
    BowVector q;
    s.voc->transform(s.images[i], &q);
    const auto r = db.query(q, 2, 1000);
    ASSERT_EQ(r.size(), 2u);
    EXPECT_EQ(r[0].keyframe_index, static_cast<int>(i));
    EXPECT_GT(r[0].score, 0.999);
    EXPECT_LT(r[1].score, 0.5);
  }
}

/// A trajectory in a hall the vocabulary never saw: 36 views on a circle, looking outwards every
/// 10 degrees; queries rendered 2 degrees further along with 5 cm of offset and other noise.
TEST(Vocabulary, NearbyViewRanksHighestAlongATrajectory) {
  const TinySet& s = tinySet();
  auto scene = std::make_shared<render::Scene>(vins_pg_test::variedSceneParams(21));
  render::RendererOptions ro;
  ro.supersampling = 1;
  const render::Renderer r(scene, vins_render_test::eurocCam0(), ro);
  auto pose = [](double angle_deg, double radius) {
    const double a = angle_deg * M_PI / 180.0;
    return vins_render_test::lookPose(
        Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), 1.5), a, 0.1);
  };
  KeyframeDatabase db(s.voc);
  render::FrameOptions fo;
  fo.noise_sigma = 2.0;
  for (int i = 0; i < 36; ++i) {
    fo.noise_seed = static_cast<uint64_t>(i);
    db.add(i, describe(r.render(pose(10.0 * i, 1.5), fo)));
  }
  int exact = 0;
  for (int i = 0; i < 36; i += 6) {
    fo.noise_seed = 1000 + static_cast<uint64_t>(i);
    fo.gain = 0.85;
    BowVector q;
    s.voc->transform(describe(r.render(pose(10.0 * i + 2.0, 1.55), fo)), &q);
    const auto res = db.query(q, 36, 1000);
    ASSERT_FALSE(res.empty());
    double far_best = 0.0;  // views 90 degrees or more away
    for (const QueryResult& x : res) {
      const int dd = std::abs(x.keyframe_index - i);
      if (std::min(dd, 36 - dd) >= 9) far_best = std::max(far_best, x.score);
    }
    EXPECT_GT(res[0].score, 1.4 * far_best) << "query near view " << i;
    const int d = std::abs(res[0].keyframe_index - i);
    EXPECT_LE(std::min(d, 36 - d), 1)
        << "query near view " << i << " ranked view " << res[0].keyframe_index << " first";
    exact += res[0].keyframe_index == i ? 1 : 0;
    EXPECT_GT(res[0].score, 0.1);
  }
  EXPECT_GE(exact, 5) << "of 6 queries";
}

TEST(Vocabulary, ShippedFileLoadsQuickly) {
  const std::string path = VINS_POSE_GRAPH_VOCABULARY;
  if (!fs::exists(path)) GTEST_SKIP() << "no shipped vocabulary at " << path;
  const auto t0 = std::chrono::steady_clock::now();
  const Vocabulary voc = Vocabulary::load(path);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("shipped vocabulary: %zu nodes, %zu words, k=%d L=%d, loaded in %.3f s\n",
              voc.numNodes(), voc.numWords(), voc.branching(), voc.levels(), s);
  EXPECT_EQ(voc.branching(), 10);
  EXPECT_GT(voc.numWords(), 10000u);
}

TEST(Vocabulary, RejectsInvalidParams) {
  const TinySet& s = tinySet();
  VocabularyParams p;
  p.k = 1;
  EXPECT_THROW(Vocabulary::train(s.images, p), std::invalid_argument);
  p = VocabularyParams{};
  p.levels = 0;
  EXPECT_THROW(Vocabulary::train(s.images, p), std::invalid_argument);
  EXPECT_THROW(Vocabulary::train({{}, {}}, VocabularyParams{}), std::invalid_argument);
  EXPECT_THROW(Vocabulary().transform(BriefDescriptor{}), std::logic_error);
  EXPECT_THROW(KeyframeDatabase(nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace vins::pose_graph

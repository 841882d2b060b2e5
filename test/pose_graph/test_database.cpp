// Keyframe database: inverted-index scores against the direct L1 score, the index limit, and the
// loop-candidate rule (gap 50, best > 0.05, a neighbour > 0.015, oldest candidate).
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "vins/pose_graph/keyframe_database.h"
#include "vins/pose_graph/vocabulary.h"

namespace vins::pose_graph {
namespace {

BriefDescriptor randomDescriptor(std::mt19937_64& rng) {
  return BriefDescriptor{rng(), rng(), rng(), rng()};
}

/// A small vocabulary over random descriptors and random "images" built from its words.
struct RandomWorld {
  std::shared_ptr<const Vocabulary> voc;
  std::vector<std::vector<BriefDescriptor>> images;
};

const RandomWorld& randomWorld() {
  static const RandomWorld w = [] {
    RandomWorld out;
    std::mt19937_64 rng(7);
    std::vector<BriefDescriptor> pool(400);
    for (auto& d : pool) d = randomDescriptor(rng);
    for (int i = 0; i < 150; ++i) {
      std::vector<BriefDescriptor> img;
      for (int j = 0; j < 60; ++j) img.push_back(pool[rng() % pool.size()]);
      out.images.push_back(img);
    }
    VocabularyParams p;
    p.k = 8;
    p.levels = 3;
    out.voc = std::make_shared<Vocabulary>(Vocabulary::train(out.images, p));
    return out;
  }();
  return w;
}

TEST(KeyframeDatabase, InvertedIndexScoresEqualTheL1Score) {
  const RandomWorld& w = randomWorld();
  KeyframeDatabase db(w.voc);
  std::vector<BowVector> bows(w.images.size());
  for (size_t i = 0; i < w.images.size(); ++i) {
    w.voc->transform(w.images[i], &bows[i]);
    db.add(static_cast<int>(10 * i), w.images[i]);
  }
  EXPECT_EQ(db.size(), w.images.size());
  const BowVector& q = bows[17];
  const auto res = db.query(q, 1000, 100000);
  ASSERT_GT(res.size(), 100u);
  EXPECT_EQ(res[0].keyframe_index, 170);
  for (size_t i = 0; i < res.size(); ++i) {
    const size_t entry = static_cast<size_t>(res[i].keyframe_index / 10);
    EXPECT_NEAR(res[i].score, Vocabulary::score(q, bows[entry]), 1e-6);
    if (i > 0) {
      EXPECT_GE(res[i - 1].score, res[i].score);
    }
  }
  // The index limit: only keyframes <= max_keyframe_index, and max_results.
  const auto limited = db.query(q, 5, 995);
  ASSERT_EQ(limited.size(), 5u);
  for (const auto& r : limited) EXPECT_LE(r.keyframe_index, 995);
  EXPECT_TRUE(db.query(q, 5, -1).empty());
  EXPECT_EQ(db.entryOf(170), std::optional<size_t>(17));
  EXPECT_FALSE(db.entryOf(171).has_value());
  EXPECT_GT(db.entryMemoryBytes(17), 0u);
  EXPECT_THROW(db.add(5, w.images[0]), std::invalid_argument);  // not increasing
}

TEST(LoopCandidate, RuleOfTheOriginal) {
  LoopCandidateParams p;  // gap 50, 4 results, 0.05, neighbour 0.015
  p.oldest_score_ratio = 0.0;  // the original's: the oldest above 0.015, whatever the best scores
  using R = std::vector<QueryResult>;
  // Too early: the query index must exceed the gap.
  EXPECT_FALSE(selectLoopCandidate(50, R{{0, 0.9}, {1, 0.5}}, p).keyframe_index);
  // Best not above 0.05.
  EXPECT_FALSE(selectLoopCandidate(200, R{{10, 0.05}, {11, 0.04}}, p).keyframe_index);
  // Best above 0.05 but no neighbour above 0.015.
  EXPECT_FALSE(selectLoopCandidate(200, R{{10, 0.3}, {80, 0.015}, {90, 0.01}}, p).keyframe_index);
  LoopCandidateParams alone = p;
  alone.require_neighbour = false;
  EXPECT_EQ(selectLoopCandidate(200, R{{10, 0.3}, {80, 0.015}}, alone).keyframe_index,
            std::optional<int>(10));
  // With a neighbour: the oldest result above 0.015.
  EXPECT_EQ(
      selectLoopCandidate(200, R{{40, 0.3}, {12, 0.02}, {30, 0.1}, {5, 0.01}}, p).keyframe_index,
      std::optional<int>(12));
  // Results newer than query - gap are ignored even when they score best.
  EXPECT_EQ(selectLoopCandidate(200, R{{170, 0.9}, {150, 0.2}, {149, 0.1}}, p).keyframe_index,
            std::optional<int>(149));
  EXPECT_FALSE(selectLoopCandidate(200, R{{151, 0.9}, {199, 0.2}}, p).keyframe_index);
  // Only the 4 best count: a fifth older one is not picked.
  EXPECT_EQ(selectLoopCandidate(200, R{{40, 0.3}, {41, 0.2}, {42, 0.2}, {43, 0.2}, {1, 0.1}}, p)
                .keyframe_index,
            std::optional<int>(40));
  LoopCandidateParams bad = p;
  bad.min_score = 2.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = p;
  bad.oldest_score_ratio = 1.5;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(LoopCandidate, OldestOnlyAmongResultsCloseToTheBest) {
  const LoopCandidateParams p;  // oldest_score_ratio 0.75 by default
  EXPECT_DOUBLE_EQ(p.oldest_score_ratio, 0.75);
  using R = std::vector<QueryResult>;
  // 12 (0.02) and 30 (0.1) are far below 0.75 x 0.3: the best one is the candidate.
  EXPECT_EQ(
      selectLoopCandidate(200, R{{40, 0.3}, {12, 0.02}, {30, 0.1}, {5, 0.01}}, p).keyframe_index,
      std::optional<int>(40));
  // 30 scores 0.75 x 0.3 or more: the oldest of those two.
  EXPECT_EQ(
      selectLoopCandidate(200, R{{40, 0.3}, {12, 0.02}, {30, 0.225}, {5, 0.01}}, p).keyframe_index,
      std::optional<int>(30));
  // The neighbour check is unchanged: it still needs a second result above 0.015.
  EXPECT_FALSE(selectLoopCandidate(200, R{{40, 0.3}, {12, 0.01}}, p).keyframe_index);
}

TEST(LoopCandidate, FromTheDatabase) {
  const RandomWorld& w = randomWorld();
  KeyframeDatabase db(w.voc);
  for (int i = 0; i < 120; ++i) db.add(i, w.images[static_cast<size_t>(i)]);
  // The query repeats image 30 with a few descriptors changed, at index 120.
  std::vector<BriefDescriptor> q_desc = w.images[30];
  for (int j = 0; j < 10; ++j)
    q_desc[static_cast<size_t>(j)] = w.images[31][static_cast<size_t>(j)];
  BowVector q;
  w.voc->transform(q_desc, &q);
  const LoopCandidate c = findLoopCandidate(db, 120, q, LoopCandidateParams{});
  ASSERT_FALSE(c.results.empty());
  EXPECT_EQ(c.results[0].keyframe_index, 30);
  for (const auto& r : c.results) EXPECT_LE(r.keyframe_index, 70);
  ASSERT_TRUE(c.keyframe_index.has_value());
  // The oldest result above 0.015 and 0.75 of the best (random images share words, so it may be
  // older than 30).
  int oldest = 1000;
  for (const auto& r : c.results) {
    if (r.score > 0.015 && r.score >= 0.75 * c.results[0].score) {
      oldest = std::min(oldest, r.keyframe_index);
    }
  }
  EXPECT_EQ(*c.keyframe_index, oldest);
  // Queried as keyframe 70 the match at 30 is too recent: 70 - 50 = 20.
  const LoopCandidate early = findLoopCandidate(db, 70, q, LoopCandidateParams{});
  for (const auto& r : early.results) EXPECT_LE(r.keyframe_index, 20);
}

}  // namespace
}  // namespace vins::pose_graph

#pragma once
/// @file
/// @brief Keyframe database over a vocabulary: bags of words with an inverted index
/// (word -> (entry, weight)) for scoring and a direct index (entry -> node at one tree level ->
/// descriptor indices) for matching; plus the loop-candidate rule of the original.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "vins/pose_graph/vocabulary.h"

namespace vins::pose_graph {

/// @brief One scored database entry.
struct QueryResult {
  int keyframe_index = -1;
  double score = 0.0;
};

/// @brief Bags of words of the keyframes added so far, scored by the L1 score through an inverted
/// index. Keyframe indices are the caller's (strictly increasing as added).
class KeyframeDatabase {
 public:
  /// @brief @p direct_index_level: tree depth of the direct index (1 = the root's children).
  /// Throws std::invalid_argument on a null or empty vocabulary.
  explicit KeyframeDatabase(std::shared_ptr<const Vocabulary> vocabulary,
                            int direct_index_level = 2);

  /// @brief Transforms @p descriptors and adds them as @p keyframe_index; returns the entry.
  /// Throws std::invalid_argument when @p keyframe_index is not above the last one added.
  size_t add(int keyframe_index, const std::vector<BriefDescriptor>& descriptors);
  /// @brief Adds an already transformed keyframe (e.g. loaded from a map).
  size_t add(int keyframe_index, BowVector bow, FeatureVector direct);

  /// @brief The @p max_results best entries with keyframe index <= @p max_keyframe_index and a
  /// positive score, best first (ties: older first).
  std::vector<QueryResult> query(const BowVector& bow, int max_results,
                                 int max_keyframe_index) const;

  size_t size() const { return entries_.size(); }
  const Vocabulary& vocabulary() const { return *vocabulary_; }
  int directIndexLevel() const { return direct_index_level_; }
  /// @brief The entry holding @p keyframe_index, or std::nullopt.
  std::optional<size_t> entryOf(int keyframe_index) const;
  int keyframeIndex(size_t entry) const { return entries_.at(entry).keyframe_index; }
  const BowVector& bow(size_t entry) const { return entries_.at(entry).bow; }
  const FeatureVector& directIndex(size_t entry) const { return entries_.at(entry).direct; }
  /// @brief Heap bytes of one entry: its BoW vector, direct index and inverted-index postings.
  size_t entryMemoryBytes(size_t entry) const;

 private:
  struct Entry {
    int keyframe_index = -1;
    BowVector bow;
    FeatureVector direct;
  };
  struct Posting {
    uint32_t entry;
    float weight;
  };

  std::shared_ptr<const Vocabulary> vocabulary_;
  int direct_index_level_;
  std::vector<Entry> entries_;
  std::vector<std::vector<Posting>> inverted_;  ///< per word, entries in insertion order
};

/// @brief The loop-candidate rule (named after the original's constants).
///
/// VINS-Mono's paper says "DBoW2 returns loop-closure candidates after temporal and geometrical
/// consistency check"; its code does not use DLoopDetector's temporal consistency but this rule:
/// query the @p max_results (4) best keyframes at least @p min_index_gap (50) older than the
/// query (index <= query - gap; none while the query index is <= the gap); a loop is found when the
/// best scores above @p min_score (0.05) and at least one other of those results scores above
/// @p min_neighbour_score (0.015), a check that similar keyframes cluster around a true place
/// (neighbouring consistency). The candidate returned is then the oldest result scoring above
/// @p min_neighbour_score (older keyframes have a better-corrected pose) and, ours, at least
/// @p oldest_score_ratio times the best score (0: the original's rule). Without that second
/// condition, in a database downsampled by place (held keyframes some 0.3 m apart) the oldest of
/// the four results is often a few spacings from the query: on the test bench's loop sequence
/// the median loop baseline grew from 0.18 to 0.46 m and the loop-closed ATE from 0.016 to
/// 0.020 m; with 0.75 both stay as with every keyframe held.
struct LoopCandidateParams {
  int min_index_gap = 50;
  int max_results = 4;
  double min_score = 0.05;
  double min_neighbour_score = 0.015;
  double oldest_score_ratio = 0.75;
  bool require_neighbour = true;  ///< false: the best result alone decides (the brief's minimum)
  /// @brief Throws std::invalid_argument on a negative gap, max_results < 1 or a score or ratio
  /// outside [0, 1].
  void validate() const;
};

/// @brief What selectLoopCandidate() decided, with the query results it saw.
struct LoopCandidate {
  std::optional<int> keyframe_index;  ///< the candidate, or none
  std::vector<QueryResult> results;   ///< the database's results (best first)
};

/// @brief Applies LoopCandidateParams to @p results of a query by keyframe @p query_index.
LoopCandidate selectLoopCandidate(int query_index, std::vector<QueryResult> results,
                                  const LoopCandidateParams& params);
/// @brief Queries @p db with @p bow for keyframe @p query_index and applies the rule.
LoopCandidate findLoopCandidate(const KeyframeDatabase& db, int query_index, const BowVector& bow,
                                const LoopCandidateParams& params);

}  // namespace vins::pose_graph

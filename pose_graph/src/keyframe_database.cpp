#include "vins/pose_graph/keyframe_database.h"

#include <algorithm>
#include <stdexcept>

namespace vins::pose_graph {

KeyframeDatabase::KeyframeDatabase(std::shared_ptr<const Vocabulary> vocabulary,
                                   int direct_index_level)
    : vocabulary_(std::move(vocabulary)), direct_index_level_(direct_index_level) {
  if (!vocabulary_ || vocabulary_->empty()) {
    throw std::invalid_argument("KeyframeDatabase: null or empty vocabulary");
  }
  inverted_.resize(vocabulary_->numWords());
}

size_t KeyframeDatabase::add(int keyframe_index, const std::vector<BriefDescriptor>& descriptors) {
  BowVector bow;
  FeatureVector direct;
  vocabulary_->transform(descriptors, &bow, &direct, direct_index_level_);
  return add(keyframe_index, std::move(bow), std::move(direct));
}

size_t KeyframeDatabase::add(int keyframe_index, BowVector bow, FeatureVector direct) {
  if (!entries_.empty() && keyframe_index <= entries_.back().keyframe_index) {
    throw std::invalid_argument("KeyframeDatabase::add: keyframe index " +
                                std::to_string(keyframe_index) + " not above the last one (" +
                                std::to_string(entries_.back().keyframe_index) + ")");
  }
  const uint32_t entry = static_cast<uint32_t>(entries_.size());
  for (const auto& [word, weight] : bow) {
    if (word >= inverted_.size()) {
      throw std::invalid_argument("KeyframeDatabase::add: word id beyond the vocabulary");
    }
    inverted_[word].push_back(Posting{entry, weight});
  }
  entries_.push_back(Entry{keyframe_index, std::move(bow), std::move(direct)});
  return entry;
}

std::vector<QueryResult> KeyframeDatabase::query(const BowVector& bow, int max_results,
                                                 int max_keyframe_index) const {
  std::vector<QueryResult> out;
  if (max_results <= 0 || entries_.empty()) return out;
  // Entries are in increasing keyframe order: the allowed ones are a prefix.
  const auto end =
      std::upper_bound(entries_.begin(), entries_.end(), max_keyframe_index,
                       [](int value, const Entry& e) { return value < e.keyframe_index; });
  const uint32_t num_allowed = static_cast<uint32_t>(end - entries_.begin());
  if (num_allowed == 0) return out;
  // L1 score of normalized vectors = sum over common words of min(q_w, v_w).
  std::vector<double> scores(num_allowed, 0.0);
  for (const auto& [word, q] : bow) {
    if (word >= inverted_.size()) continue;
    for (const Posting& p : inverted_[word]) {
      if (p.entry >= num_allowed) break;  // postings are in entry order
      scores[p.entry] += std::min(q, p.weight);
    }
  }
  std::vector<uint32_t> order;
  for (uint32_t e = 0; e < num_allowed; ++e) {
    if (scores[e] > 0.0) order.push_back(e);
  }
  const size_t n = std::min(order.size(), static_cast<size_t>(max_results));
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(n), order.end(),
                    [&](uint32_t a, uint32_t b) {
                      if (scores[a] != scores[b]) return scores[a] > scores[b];
                      return a < b;
                    });
  for (size_t i = 0; i < n; ++i) {
    out.push_back(QueryResult{entries_[order[i]].keyframe_index, std::min(1.0, scores[order[i]])});
  }
  return out;
}

std::optional<size_t> KeyframeDatabase::entryOf(int keyframe_index) const {
  const auto it =
      std::lower_bound(entries_.begin(), entries_.end(), keyframe_index,
                       [](const Entry& e, int value) { return e.keyframe_index < value; });
  if (it == entries_.end() || it->keyframe_index != keyframe_index) return std::nullopt;
  return static_cast<size_t>(it - entries_.begin());
}

size_t KeyframeDatabase::entryMemoryBytes(size_t entry) const {
  const Entry& e = entries_.at(entry);
  size_t bytes = sizeof(Entry) + e.bow.capacity() * sizeof(BowVector::value_type) +
                 e.direct.capacity() * sizeof(FeatureVector::value_type);
  for (const auto& node : e.direct) bytes += node.second.capacity() * sizeof(uint32_t);
  bytes += e.bow.size() * sizeof(Posting);  // its postings in the inverted index
  return bytes;
}

void LoopCandidateParams::validate() const {
  if (min_index_gap < 0) throw std::invalid_argument("LoopCandidateParams: min_index_gap < 0");
  if (max_results < 1) throw std::invalid_argument("LoopCandidateParams: max_results < 1");
  if (!(min_score >= 0.0 && min_score <= 1.0) ||
      !(min_neighbour_score >= 0.0 && min_neighbour_score <= 1.0) ||
      !(oldest_score_ratio >= 0.0 && oldest_score_ratio <= 1.0)) {
    throw std::invalid_argument("LoopCandidateParams: scores and ratio must be in [0, 1]");
  }
}

LoopCandidate selectLoopCandidate(int query_index, std::vector<QueryResult> results,
                                  const LoopCandidateParams& params) {
  LoopCandidate out;
  results.erase(std::remove_if(results.begin(), results.end(),
                               [&](const QueryResult& r) {
                                 return r.keyframe_index > query_index - params.min_index_gap;
                               }),
                results.end());
  std::stable_sort(results.begin(), results.end(),
                   [](const QueryResult& a, const QueryResult& b) { return a.score > b.score; });
  if (static_cast<int>(results.size()) > params.max_results) {
    results.resize(static_cast<size_t>(params.max_results));
  }
  out.results = results;
  if (query_index <= params.min_index_gap || results.empty()) return out;
  if (!(results[0].score > params.min_score)) return out;
  if (!params.require_neighbour) {
    out.keyframe_index = results[0].keyframe_index;
    return out;
  }
  bool neighbour = false;
  for (size_t i = 1; i < results.size(); ++i) {
    if (results[i].score > params.min_neighbour_score) neighbour = true;
  }
  if (!neighbour) return out;
  int oldest = results[0].keyframe_index;
  const double min_oldest_score = params.oldest_score_ratio * results[0].score;
  for (const QueryResult& r : results) {
    if (r.score > params.min_neighbour_score && r.score >= min_oldest_score) {
      oldest = std::min(oldest, r.keyframe_index);
    }
  }
  out.keyframe_index = oldest;
  return out;
}

LoopCandidate findLoopCandidate(const KeyframeDatabase& db, int query_index, const BowVector& bow,
                                const LoopCandidateParams& params) {
  params.validate();
  return selectLoopCandidate(
      query_index, db.query(bow, params.max_results, query_index - params.min_index_gap), params);
}

}  // namespace vins::pose_graph

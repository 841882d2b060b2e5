#include "vins/pose_graph/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>

namespace vins::pose_graph {
namespace {

constexpr char kMagic[8] = {'V', 'I', 'N', 'S', 'V', 'O', 'C', '\0'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 40;
constexpr size_t kNodeBytes = 40;

uint64_t fnv1a(const unsigned char* data, size_t n) {
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < n; ++i) {
    h ^= data[i];
    h *= 1099511628211ull;
  }
  return h;
}

void putU32(std::vector<unsigned char>* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<unsigned char>(v >> (8 * i)));
}
void putU64(std::vector<unsigned char>* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<unsigned char>(v >> (8 * i)));
}
uint32_t getU32(const unsigned char* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(p[i]) << (8 * i);
  return v;
}
uint64_t getU64(const unsigned char* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

/// Bitwise majority of the descriptors @p members index: bit set when more than half have it.
BriefDescriptor majority(const std::vector<BriefDescriptor>& all,
                         const std::vector<uint32_t>& members) {
  std::array<uint32_t, kBriefBits> counts{};
  for (uint32_t m : members) {
    const BriefDescriptor& d = all[m];
    for (int w = 0; w < 4; ++w) {
      uint64_t bits = d[w];
      while (bits != 0) {
        const int b = __builtin_ctzll(bits);
        ++counts[w * 64 + b];
        bits &= bits - 1;
      }
    }
  }
  BriefDescriptor c{0, 0, 0, 0};
  const size_t n = members.size();
  for (int i = 0; i < kBriefBits; ++i) {
    if (2 * static_cast<size_t>(counts[i]) > n) c[i >> 6] |= uint64_t{1} << (i & 63);
  }
  return c;
}

/// Uniform in [0, 1) from one 32-bit draw (the standard's distributions are not portable).
double uniform01(std::mt19937& rng) { return static_cast<double>(rng()) / 4294967296.0; }

/// k-means++ seeding in Hamming space: up to k distinct centres among @p members.
std::vector<BriefDescriptor> seedCentres(const std::vector<BriefDescriptor>& all,
                                         const std::vector<uint32_t>& members, int k,
                                         std::mt19937& rng) {
  std::vector<BriefDescriptor> centres;
  const size_t n = members.size();
  centres.push_back(all[members[std::min<size_t>(n - 1, static_cast<size_t>(uniform01(rng) * n))]]);
  std::vector<double> d2(n);
  for (size_t i = 0; i < n; ++i) {
    const double d = hammingDistance(all[members[i]], centres[0]);
    d2[i] = d * d;
  }
  while (static_cast<int>(centres.size()) < k) {
    double total = 0.0;
    for (double v : d2) total += v;
    if (total <= 0.0) break;  // every member equals a centre
    const double r = uniform01(rng) * total;
    double acc = 0.0;
    size_t pick = n - 1;
    for (size_t i = 0; i < n; ++i) {
      acc += d2[i];
      if (acc > r && d2[i] > 0.0) {
        pick = i;
        break;
      }
    }
    if (d2[pick] <= 0.0) {  // rounding at the very end of the scan: take the last positive one
      for (size_t i = n; i-- > 0;) {
        if (d2[i] > 0.0) {
          pick = i;
          break;
        }
      }
    }
    centres.push_back(all[members[pick]]);
    for (size_t i = 0; i < n; ++i) {
      const double d = hammingDistance(all[members[i]], centres.back());
      d2[i] = std::min(d2[i], d * d);
    }
  }
  return centres;
}

int nearest(const std::vector<BriefDescriptor>& centres, const BriefDescriptor& d) {
  int best = 0, best_dist = kBriefBits + 1;
  for (size_t c = 0; c < centres.size(); ++c) {
    const int dist = hammingDistance(centres[c], d);
    if (dist < best_dist) {
      best_dist = dist;
      best = static_cast<int>(c);
    }
  }
  return best;
}

class Builder {
 public:
  Builder(const std::vector<BriefDescriptor>& all, const VocabularyParams& params,
          std::vector<Vocabulary::Node>* nodes)
      : all_(all), params_(params), nodes_(nodes) {}

  void build(NodeId node, const std::vector<uint32_t>& members, int depth) {
    if (depth >= params_.levels || static_cast<int>(members.size()) <= params_.k) return;
    std::mt19937 rng(params_.seed ^ (0x9E3779B9u * (node + 1)));
    std::vector<BriefDescriptor> centres = seedCentres(all_, members, params_.k, rng);
    if (centres.size() < 2) return;  // all members equal
    std::vector<int> assignment(members.size(), -1);
    for (int it = 0; it < params_.max_iterations; ++it) {
      bool changed = false;
      for (size_t i = 0; i < members.size(); ++i) {
        const int c = nearest(centres, all_[members[i]]);
        if (c != assignment[i]) {
          assignment[i] = c;
          changed = true;
        }
      }
      if (!changed) break;
      std::vector<std::vector<uint32_t>> groups(centres.size());
      for (size_t i = 0; i < members.size(); ++i) groups[assignment[i]].push_back(members[i]);
      for (size_t c = 0; c < centres.size(); ++c) {
        if (!groups[c].empty()) centres[c] = majority(all_, groups[c]);
      }
    }
    std::vector<std::vector<uint32_t>> groups(centres.size());
    for (size_t i = 0; i < members.size(); ++i) groups[assignment[i]].push_back(members[i]);
    const NodeId first = static_cast<NodeId>(nodes_->size());
    std::vector<std::pair<NodeId, size_t>> children;
    for (size_t c = 0; c < centres.size(); ++c) {
      if (groups[c].empty()) continue;
      Vocabulary::Node child;
      child.descriptor = centres[c];
      child.parent = node;
      children.emplace_back(static_cast<NodeId>(nodes_->size()), c);
      nodes_->push_back(child);
    }
    if (children.size() < 2) {  // degenerate split: keep this node a leaf
      nodes_->resize(first);
      return;
    }
    for (const auto& [child, c] : children) build(child, groups[c], depth + 1);
  }

 private:
  const std::vector<BriefDescriptor>& all_;
  const VocabularyParams& params_;
  std::vector<Vocabulary::Node>* nodes_;
};

}  // namespace

void VocabularyParams::validate() const {
  if (k < 2 || k > 64) throw std::invalid_argument("VocabularyParams: k must be in [2, 64]");
  if (levels < 1 || levels > 10) {
    throw std::invalid_argument("VocabularyParams: levels must be in [1, 10]");
  }
  if (max_iterations < 1) throw std::invalid_argument("VocabularyParams: max_iterations < 1");
}

Vocabulary Vocabulary::train(const std::vector<std::vector<BriefDescriptor>>& images,
                             const VocabularyParams& params,
                             std::shared_ptr<const BriefPattern> pattern) {
  params.validate();
  std::vector<BriefDescriptor> all;
  for (const auto& img : images) all.insert(all.end(), img.begin(), img.end());
  if (all.empty()) throw std::invalid_argument("Vocabulary::train: no training descriptors");

  Vocabulary voc;
  voc.k_ = params.k;
  voc.levels_ = params.levels;
  voc.num_training_images_ = static_cast<uint32_t>(images.size());
  voc.pattern_ = std::move(pattern);
  voc.nodes_.emplace_back();  // root
  std::vector<uint32_t> members(all.size());
  for (size_t i = 0; i < all.size(); ++i) members[i] = static_cast<uint32_t>(i);
  Builder builder(all, params, &voc.nodes_);
  builder.build(0, members, 0);
  // Children are appended consecutively, but a subtree is built depth first; link() derives the
  // child ranges from the parents and needs each parent's children consecutive, which they are.
  const std::string problem = voc.link();
  if (!problem.empty()) throw std::logic_error("Vocabulary::train: " + problem);

  // idf from the training images, through the same descent as transform().
  std::vector<uint32_t> images_with_word(voc.word_nodes_.size(), 0);
  std::vector<uint32_t> last_image(voc.word_nodes_.size(), 0xFFFFFFFFu);
  for (size_t i = 0; i < images.size(); ++i) {
    for (const BriefDescriptor& d : images[i]) {
      const WordId w = voc.transform(d);
      if (last_image[w] != i) {
        last_image[w] = static_cast<uint32_t>(i);
        ++images_with_word[w];
      }
    }
  }
  const double n_images = static_cast<double>(images.size());
  for (size_t w = 0; w < voc.word_nodes_.size(); ++w) {
    voc.nodes_[voc.word_nodes_[w]].weight =
        images_with_word[w] > 0 ? static_cast<float>(std::log(n_images / images_with_word[w]))
                                : 0.0f;
  }
  return voc;
}

std::string Vocabulary::link() {
  if (nodes_.empty()) return "no nodes";
  if (nodes_[0].parent != kNoNode) return "node 0 is not a root";
  for (Node& n : nodes_) {
    n.first_child = kNoNode;
    n.num_children = 0;
    n.word = kNoNode;
  }
  nodes_[0].depth = 0;
  for (size_t i = 1; i < nodes_.size(); ++i) {
    const NodeId p = nodes_[i].parent;
    if (p == kNoNode || p >= i) return "node " + std::to_string(i) + " has an invalid parent";
    Node& parent = nodes_[p];
    if (parent.num_children == 0) {
      parent.first_child = static_cast<NodeId>(i);
    } else if (parent.first_child + parent.num_children != i) {
      return "children of node " + std::to_string(p) + " are not consecutive";
    }
    ++parent.num_children;
    if (static_cast<int>(parent.num_children) > k_) {
      return "node " + std::to_string(p) + " has more than k children";
    }
    nodes_[i].depth = parent.depth + 1;
    if (static_cast<int>(nodes_[i].depth) > levels_) {
      return "node " + std::to_string(i) + " is deeper than L";
    }
  }
  word_nodes_.clear();
  for (size_t i = 0; i < nodes_.size(); ++i) {
    if (nodes_[i].num_children == 0) {
      nodes_[i].word = static_cast<WordId>(word_nodes_.size());
      word_nodes_.push_back(static_cast<NodeId>(i));
    } else if (nodes_[i].weight != 0.0f) {
      return "inner node " + std::to_string(i) + " has a weight";
    }
    if (!std::isfinite(nodes_[i].weight) || nodes_[i].weight < 0.0f) {
      return "node " + std::to_string(i) + " has an invalid weight";
    }
  }
  return {};
}

void Vocabulary::save(const std::string& path) const {
  if (nodes_.empty()) throw VocabularyError("Vocabulary::save: empty vocabulary (" + path + ")");
  std::vector<unsigned char> buf;
  buf.reserve(kHeaderBytes + kNodeBytes * nodes_.size() + 8);
  buf.insert(buf.end(), std::begin(kMagic), std::end(kMagic));
  putU32(&buf, kVersion);
  putU32(&buf, static_cast<uint32_t>(k_));
  putU32(&buf, static_cast<uint32_t>(levels_));
  putU32(&buf, kBriefBits);
  putU64(&buf, patternChecksum());
  putU32(&buf, static_cast<uint32_t>(nodes_.size()));
  putU32(&buf, num_training_images_);
  for (const Node& n : nodes_) {
    putU32(&buf, n.parent);
    for (uint64_t w : n.descriptor) putU64(&buf, w);
    uint32_t wbits;
    std::memcpy(&wbits, &n.weight, sizeof(wbits));
    putU32(&buf, wbits);
  }
  putU64(&buf, fnv1a(buf.data(), buf.size()));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw VocabularyError("Vocabulary::save: cannot open " + path + " for writing");
  out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  if (!out) throw VocabularyError("Vocabulary::save: write failed for " + path);
}

uint64_t Vocabulary::patternChecksum() const {
  return pattern_ ? pattern_->checksum() : briefPatternChecksum();
}

Vocabulary Vocabulary::load(const std::string& path, std::shared_ptr<const BriefPattern> pattern) {
  const std::string where = "vocabulary file " + path + ": ";
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw VocabularyError(where + "cannot be opened (missing or unreadable)");
  const std::streamoff size = in.tellg();
  if (size < 0) throw VocabularyError(where + "cannot determine its size");
  std::vector<unsigned char> buf(static_cast<size_t>(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(buf.data()), size)) {
    throw VocabularyError(where + "read failed");
  }
  const uint64_t expected_pattern = pattern ? pattern->checksum() : briefPatternChecksum();
  if (buf.size() < sizeof(kMagic) || std::memcmp(buf.data(), kMagic, sizeof(kMagic)) != 0) {
    static constexpr char kYaml[] = "%YAML";
    if (buf.size() >= 5 && std::memcmp(buf.data(), kYaml, 5) == 0) {
      throw VocabularyError(where +
                            "a DBoW2 YAML vocabulary: not read (use the binary .bin vocabulary, "
                            "or retrain with vins_train_vocabulary)");
    }
    Vocabulary voc = fromOriginalBytes(buf, where);  // throws when it is not one either
    if (!pattern) {
      throw VocabularyError(
          where +
          "is the original VINS-Mono's vocabulary: its words are made with the original's BRIEF "
          "test pattern; name that pattern file (brief_pattern_file: .../brief_pattern.yml)");
    }
    voc.pattern_ = std::move(pattern);
    return voc;
  }
  if (buf.size() < kHeaderBytes + 8) {
    throw VocabularyError(where + "too short (" + std::to_string(buf.size()) +
                          " bytes) to be a vocabulary");
  }
  const uint32_t version = getU32(&buf[8]);
  if (version != kVersion) {
    throw VocabularyError(where + "unsupported version " + std::to_string(version) +
                          " (this build reads " + std::to_string(kVersion) + ")");
  }
  Vocabulary voc;
  const uint32_t k = getU32(&buf[12]), levels = getU32(&buf[16]), bits = getU32(&buf[20]);
  if (k < 2 || k > 64 || levels < 1 || levels > 10) {
    throw VocabularyError(where + "invalid k " + std::to_string(k) + " or L " +
                          std::to_string(levels));
  }
  if (bits != static_cast<uint32_t>(kBriefBits)) {
    throw VocabularyError(where + std::to_string(bits) + "-bit descriptors, expected 256");
  }
  if (getU64(&buf[24]) != expected_pattern) {
    throw VocabularyError(where + "trained with a different BRIEF test pattern than " +
                          (pattern ? pattern->source : std::string("the built-in one")));
  }
  const uint64_t n = getU32(&buf[32]);
  const uint64_t expected = kHeaderBytes + kNodeBytes * n + 8;
  if (n == 0 || buf.size() != expected) {
    throw VocabularyError(where + "corrupt or truncated: " + std::to_string(n) + " nodes need " +
                          std::to_string(expected) + " bytes, the file has " +
                          std::to_string(buf.size()));
  }
  if (getU64(&buf[buf.size() - 8]) != fnv1a(buf.data(), buf.size() - 8)) {
    throw VocabularyError(where + "checksum mismatch (corrupt file)");
  }
  voc.k_ = static_cast<int>(k);
  voc.levels_ = static_cast<int>(levels);
  voc.num_training_images_ = getU32(&buf[36]);
  voc.nodes_.resize(static_cast<size_t>(n));
  const unsigned char* p = &buf[kHeaderBytes];
  for (Node& node : voc.nodes_) {
    node.parent = getU32(p);
    for (int w = 0; w < 4; ++w) node.descriptor[w] = getU64(p + 4 + 8 * w);
    const uint32_t wbits = getU32(p + 36);
    std::memcpy(&node.weight, &wbits, sizeof(wbits));
    p += kNodeBytes;
  }
  const std::string problem = voc.link();
  if (!problem.empty()) throw VocabularyError(where + "invalid tree: " + problem);
  voc.pattern_ = std::move(pattern);
  return voc;
}

namespace {

/// The descent of Vocabulary::transform: at each node the child nearest in Hamming distance (the
/// first of equals). Compiled twice (target_clones), once with the POPCNT instruction, which the
/// x86-64 baseline lacks (its popcount is a dozen shifts and masks per word); the processor's
/// loader picks the version, both give the same words. The distance is hammingDistance()'s,
/// written with the builtin: that inline function picks its popcount by __POPCNT__, which a
/// function-level target does not define.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("popcnt", "default")))
#endif
NodeId descend(const Vocabulary::Node* nodes, const BriefDescriptor& d, int level,
               NodeId* node_at_level) {
  NodeId id = 0;
  while (nodes[id].num_children > 0) {
    const Vocabulary::Node& n = nodes[id];
    NodeId best = n.first_child;
    int best_dist = kBriefBits + 1;
    for (NodeId c = n.first_child; c < n.first_child + n.num_children; ++c) {
      const BriefDescriptor& e = nodes[c].descriptor;
      const int dist = __builtin_popcountll(e[0] ^ d[0]) + __builtin_popcountll(e[1] ^ d[1]) +
                       __builtin_popcountll(e[2] ^ d[2]) + __builtin_popcountll(e[3] ^ d[3]);
      if (dist < best_dist) {
        best_dist = dist;
        best = c;
      }
    }
    id = best;
    if (node_at_level != nullptr && static_cast<int>(nodes[id].depth) == level) {
      *node_at_level = id;
    }
  }
  return id;
}

}  // namespace

WordId Vocabulary::transform(const BriefDescriptor& d, int level, NodeId* node_at_level) const {
  if (nodes_.empty()) throw std::logic_error("Vocabulary::transform: empty vocabulary");
  if (node_at_level != nullptr && level <= 0) *node_at_level = 0;
  const NodeId id = descend(nodes_.data(), d, level, node_at_level);
  if (node_at_level != nullptr && static_cast<int>(nodes_[id].depth) < level) *node_at_level = id;
  return nodes_[id].word;
}

void Vocabulary::transform(const std::vector<BriefDescriptor>& descriptors, BowVector* bow,
                           FeatureVector* direct, int direct_level) const {
  bow->clear();
  if (direct != nullptr) direct->clear();
  if (descriptors.empty()) return;
  std::vector<std::pair<WordId, float>> words;
  std::vector<std::pair<NodeId, uint32_t>> nodes;
  words.reserve(descriptors.size());
  if (direct != nullptr) nodes.reserve(descriptors.size());
  for (size_t i = 0; i < descriptors.size(); ++i) {
    NodeId node = 0;
    const WordId w = transform(descriptors[i], direct_level, direct != nullptr ? &node : nullptr);
    const float weight = nodes_[word_nodes_[w]].weight;
    if (weight > 0.0f) words.emplace_back(w, weight);
    if (direct != nullptr) nodes.emplace_back(node, static_cast<uint32_t>(i));
  }
  std::sort(words.begin(), words.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  double total = 0.0;
  for (const auto& [w, weight] : words) {
    if (!bow->empty() && bow->back().first == w) {
      bow->back().second += weight;
    } else {
      bow->emplace_back(w, weight);
    }
    total += weight;
  }
  // tf = occurrences / descriptors is a common factor, removed by the L1 normalization.
  if (total > 0.0) {
    for (auto& e : *bow) e.second = static_cast<float>(e.second / total);
  }
  if (direct != nullptr) {
    std::stable_sort(nodes.begin(), nodes.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [node, index] : nodes) {
      if (direct->empty() || direct->back().first != node) {
        direct->emplace_back(node, std::vector<uint32_t>());
      }
      direct->back().second.push_back(index);
    }
  }
}

double Vocabulary::score(const BowVector& a, const BowVector& b) {
  double s = 0.0;
  auto ia = a.begin(), ib = b.begin();
  while (ia != a.end() && ib != b.end()) {
    if (ia->first < ib->first) {
      ++ia;
    } else if (ib->first < ia->first) {
      ++ib;
    } else {
      s += std::min(ia->second, ib->second);
      ++ia;
      ++ib;
    }
  }
  return std::clamp(s, 0.0, 1.0);
}

bool Vocabulary::operator==(const Vocabulary& other) const {
  if (k_ != other.k_ || levels_ != other.levels_ ||
      num_training_images_ != other.num_training_images_ || nodes_.size() != other.nodes_.size() ||
      patternChecksum() != other.patternChecksum()) {
    return false;
  }
  for (size_t i = 0; i < nodes_.size(); ++i) {
    const Node& x = nodes_[i];
    const Node& y = other.nodes_[i];
    if (x.parent != y.parent || x.descriptor != y.descriptor ||
        std::memcmp(&x.weight, &y.weight, sizeof(float)) != 0) {
      return false;
    }
  }
  return true;
}

}  // namespace vins::pose_graph

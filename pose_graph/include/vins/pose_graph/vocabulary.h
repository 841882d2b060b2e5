#pragma once
/// @file
/// @brief A vocabulary tree of binary words (Gálvez-López and Tardós, "Bags of Binary Words for
/// Fast Place Recognition in Image Sequences", T-RO 2012): hierarchical k-majority clustering of
/// BRIEF descriptors, TF-IDF weights and the L1 score.
///
/// Training. The root holds every training descriptor. A node at depth d < L holding more than k
/// descriptors is split by k-majority (k-medians in Hamming space): k-means++ seeding (the first
/// centre uniform, each further centre drawn with probability proportional to its squared Hamming
/// distance to the nearest centre already chosen), then alternately assign every descriptor to its
/// nearest centre (ties to the lowest index) and replace each centre by the bitwise majority of
/// its members (a bit is 1 when more than half of the members have it), until no assignment
/// changes or VocabularyParams::max_iterations. Empty clusters are dropped. A node with at most k
/// descriptors, all-equal descriptors, or at depth L is a leaf: leaves are the words, at depth
/// <= L. Node ids are creation order: a node's children are consecutive.
///
/// Weights. Word i gets idf_i = ln(N / n_i), N training images and n_i the images with at least
/// one descriptor whose descent (below) ends in word i; words that no training image reaches weigh
/// 0. An image's bag of words v has v_i = tf_i idf_i (tf_i = occurrences of word i / number of
/// descriptors), words of weight 0 left out, then L1-normalized.
///
/// Transform. A descriptor descends from the root to the child whose centre is nearest in Hamming
/// distance (ties to the lowest node id) until a leaf.
///
/// Score. s(v1, v2) = 1 - 0.5 |v1/|v1| - v2/|v2||_1 in [0, 1] (1: same bag). With both vectors
/// L1-normalized and non-negative this equals sum_i min(v1_i, v2_i) over their common words, which
/// is how it is computed.
///
/// File format (little endian), version 1:
///   offset 0  char[8]  magic "VINSVOC\0"
///          8  uint32   version (1)
///         12  uint32   k (branching factor)
///         16  uint32   L (depth levels)
///         20  uint32   descriptor bits (256)
///         24  uint64   briefPatternChecksum() of the pattern the descriptors were made with
///         32  uint32   number of nodes n (node 0 is the root)
///         36  uint32   number of training images N
///         40  n x 40 bytes, node i: uint32 parent (0xFFFFFFFF for the root), 4 x uint64
///             descriptor (the cluster centre; zero for the root), float32 weight (idf; 0 for
///             inner nodes)
///   40 + 40 n uint64   FNV-1a 64 of every preceding byte
/// load() checks the magic, the version, the size, the checksum, the BRIEF pattern and the tree
/// structure, and throws VocabularyError naming the file and the problem.
///
/// load() also reads the original VINS-Mono's binary vocabulary (`brief_k10L6.bin`), told apart
/// by its first bytes (that format has no magic; layout and checks in original_vocabulary.cpp and
/// docs/original_files.md). Its words are made of descriptors computed with the original's test
/// pattern (`brief_pattern.yml`, loadBriefPattern()), which must then be passed to load(): the
/// vocabulary carries it, and LoopClosure describes keyframes with the pattern of its vocabulary.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "vins/pose_graph/brief.h"

namespace vins::pose_graph {

using NodeId = uint32_t;
using WordId = uint32_t;
constexpr NodeId kNoNode = 0xFFFFFFFFu;

/// @brief Sparse bag of words: (word, weight) sorted by word, weights summing to 1 (or empty).
using BowVector = std::vector<std::pair<WordId, float>>;
/// @brief Direct index of one image: (node at the direct-index level, indices of the image's
/// descriptors under that node), sorted by node.
using FeatureVector = std::vector<std::pair<NodeId, std::vector<uint32_t>>>;

/// @brief A missing, unreadable, corrupt or incompatible vocabulary file.
class VocabularyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief The file format a vocabulary was read from.
enum class VocabularyFormat {
  kVins,      ///< ours (magic VINSVOC), see the file comment
  kOriginal,  ///< the original VINS-Mono's binary vocabulary (brief_k10L6.bin)
};

/// @brief Training settings.
struct VocabularyParams {
  int k = 10;               ///< branching factor
  int levels = 5;           ///< L: maximum depth of a word
  int max_iterations = 30;  ///< k-majority iterations per node at most
  uint32_t seed = 1;        ///< seeds the k-means++ draws (mixed with the node id)
  /// @brief Throws std::invalid_argument for k < 2 or > 64, levels < 1 or > 10, or
  /// max_iterations < 1.
  void validate() const;
};

/// @brief The vocabulary tree.
class Vocabulary {
 public:
  /// @brief A tree node. Inner nodes have children [first_child, first_child + num_children).
  struct Node {
    BriefDescriptor descriptor{0, 0, 0, 0};  ///< cluster centre
    NodeId parent = kNoNode;
    NodeId first_child = kNoNode;
    uint32_t num_children = 0;
    uint32_t depth = 0;     ///< root 0
    WordId word = kNoNode;  ///< leaves only
    float weight = 0.0f;    ///< idf (leaves only)
  };

  Vocabulary() = default;

  /// @brief Trains on @p images (the descriptors of each training image; images without
  /// descriptors count in N), made with @p pattern (null: the built-in one). Deterministic for
  /// given inputs and params. Throws std::invalid_argument on invalid params or when there is no
  /// descriptor at all.
  static Vocabulary train(const std::vector<std::vector<BriefDescriptor>>& images,
                          const VocabularyParams& params,
                          std::shared_ptr<const BriefPattern> pattern = nullptr);
  /// @brief Reads a file written by save() or the original's binary vocabulary (told apart by the
  /// first bytes). @p pattern: the BRIEF tests the descriptors will be computed with (null: the
  /// built-in ones); a vins file must have been trained with them, an original one needs the
  /// original's pattern here (it cannot be checked: that format does not record it; null is
  /// refused). Throws VocabularyError naming the file and the problem; never aborts.
  static Vocabulary load(const std::string& path,
                         std::shared_ptr<const BriefPattern> pattern = nullptr);
  /// @brief Writes the file format above; throws VocabularyError when the file cannot be written.
  void save(const std::string& path) const;
  /// @brief Writes the original's binary format (original_vocabulary.cpp): the same tree, word ids
  /// in node order, weights as float64. Throws VocabularyError when the file cannot be written.
  void saveOriginal(const std::string& path) const;

  bool empty() const { return nodes_.empty(); }
  int branching() const { return k_; }
  int levels() const { return levels_; }
  size_t numNodes() const { return nodes_.size(); }
  size_t numWords() const { return word_nodes_.size(); }
  uint32_t numTrainingImages() const { return num_training_images_; }
  VocabularyFormat format() const { return format_; }
  /// @brief The BRIEF tests the words were made with (null: the built-in ones).
  const std::shared_ptr<const BriefPattern>& pattern() const { return pattern_; }
  /// @brief briefPatternChecksum() of those tests.
  uint64_t patternChecksum() const;
  const std::vector<Node>& nodes() const { return nodes_; }
  /// @brief The leaf node of @p word.
  NodeId wordNode(WordId word) const { return word_nodes_.at(word); }
  float wordWeight(WordId word) const { return nodes_[word_nodes_.at(word)].weight; }

  /// @brief The word of @p d; fills @p node_at_level (when not null) with the node at depth
  /// @p level on the descent path, or the leaf when the leaf is shallower. Throws std::logic_error
  /// on an empty vocabulary.
  WordId transform(const BriefDescriptor& d, int level = 0, NodeId* node_at_level = nullptr) const;
  /// @brief Bag of words of an image (see the file comment) and, when @p direct is not null, its
  /// direct index at depth @p direct_level (1 = the root's children).
  void transform(const std::vector<BriefDescriptor>& descriptors, BowVector* bow,
                 FeatureVector* direct = nullptr, int direct_level = 2) const;

  /// @brief L1 score in [0, 1] of two bags of words (see the file comment).
  static double score(const BowVector& a, const BowVector& b);

  /// @brief Same tree (structure, centres, weights bit for bit), parameters and pattern.
  bool operator==(const Vocabulary& other) const;
  bool operator!=(const Vocabulary& other) const { return !(*this == other); }

 private:
  /// Sets first_child / num_children / depth / word from the parents and checks the structure;
  /// returns an empty string or the problem.
  std::string link();
  /// The original's format (original_vocabulary.cpp); @p bytes is the whole file.
  static Vocabulary fromOriginalBytes(const std::vector<unsigned char>& bytes,
                                      const std::string& where);

  int k_ = 0;
  int levels_ = 0;
  uint32_t num_training_images_ = 0;
  std::vector<Node> nodes_;
  std::vector<NodeId> word_nodes_;
  std::shared_ptr<const BriefPattern> pattern_;  ///< null: built-in
  VocabularyFormat format_ = VocabularyFormat::kVins;
};

}  // namespace vins::pose_graph

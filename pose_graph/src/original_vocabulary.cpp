// The original VINS-Mono's binary vocabulary (brief_k10L6.bin): reader and writer.
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "vins/pose_graph/vocabulary.h"

namespace vins::pose_graph {

// The original's binary vocabulary. The original loads its DBoW2 BRIEF vocabulary through a
// small serialization of its own (VocabularyBinary, in its pose_graph/src/ThirdParty, read by
// TemplatedVocabulary::loadBin): a header struct, then the node and word arrays, each written raw
// from memory. So the file is x86-64 little endian with the structs' natural alignment, and has no
// magic, no version and no checksum. Field by field:
//
//   offset 0    int32    k              branching factor (10 in brief_k10L6.bin)
//          4    int32    L              depth levels (6)
//          8    int32    scoringType    DBoW2 ScoringType: 0 L1_NORM, 1 L2_NORM, 2 CHI_SQUARE,
//                                       3 KL, 4 BHATTACHARYYA, 5 DOT_PRODUCT
//         12    int32    weightingType  DBoW2 WeightingType: 0 TF_IDF, 1 TF, 2 IDF, 3 BINARY
//         16    int32    nNodes         number of nodes stored: every node but the root
//         20    int32    nWords         number of words (leaves)
//         24    nNodes records of 48 bytes, one per node:
//                 +0   int32      nodeId    1 .. nNodes (the root is node 0 and is not stored)
//                 +4   int32      parentId  0 .. nNodes (0: a child of the root)
//                 +8   float64    weight    the word's idf ln(N / n_i); 0 for inner nodes
//                 +16  4 x uint64 descriptor, the cluster centre: bit i of the 256-bit BRIEF
//                                 descriptor is bit i % 64 of the (i / 64)-th uint64 (the block
//                                 order of boost::dynamic_bitset, which the original builds from
//                                 these four blocks)
//   24 + 48 nNodes   nWords records of 8 bytes, one per word:
//                 +0   int32      nodeId    the word's leaf node
//                 +4   int32      wordId    0 .. nWords - 1
//   end = 24 + 48 nNodes + 8 nWords (nothing follows).
//
// A node's children are the nodes naming it as their parent, in file order; a descriptor descends
// from the root to the child at the smallest Hamming distance, the first of equal ones (DBoW2's
// transform, a strict <), until a leaf. The original reads the arrays without any check (a missing
// or short file gives a garbage nNodes and std::length_error); here the reader checks the size,
// the header values, that node and word ids are in range and unique, that the nodes form one tree
// from the root, that the words are exactly the leaves, that no node is deeper than L or has more
// than k children, and that the weights are finite and non-negative, and throws VocabularyError.
// Only tf-idf weighting with the L1 score (the original's, DBoW2's defaults) is implemented.
//
// Our tree numbers the nodes so that a node's children are consecutive, in the order they are
// created when every node's children are numbered before any grandchild (DBoW2's own creation
// order, which its files keep); the reader renumbers the nodes that way, children in file order,
// so that a file written from such a tree is read back with the same node and word ids. The
// weights become float32 (ours), a relative change below 6e-8.

namespace {

constexpr size_t kOriginalHeaderBytes = 24;
constexpr size_t kOriginalNodeBytes = 48;
constexpr size_t kOriginalWordBytes = 8;

int32_t getI32(const unsigned char* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(p[i]) << (8 * i);
  int32_t out;
  std::memcpy(&out, &v, sizeof(out));
  return out;
}
uint64_t getU64(const unsigned char* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}
double getF64(const unsigned char* p) {
  const uint64_t v = getU64(p);
  double d;
  std::memcpy(&d, &v, sizeof(d));
  return d;
}
void putI32(std::vector<unsigned char>* out, int32_t v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof(u));
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<unsigned char>(u >> (8 * i)));
}
void putU64(std::vector<unsigned char>* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<unsigned char>(v >> (8 * i)));
}

}  // namespace

Vocabulary Vocabulary::fromOriginalBytes(const std::vector<unsigned char>& buf,
                                         const std::string& where) {
  if (buf.size() < kOriginalHeaderBytes) {
    throw VocabularyError(where + "too short (" + std::to_string(buf.size()) +
                          " bytes) to be a vocabulary of either format (ours starts with "
                          "'VINSVOC', the original's with a 24-byte header)");
  }
  const int32_t k = getI32(&buf[0]), levels = getI32(&buf[4]);
  const int32_t scoring = getI32(&buf[8]), weighting = getI32(&buf[12]);
  const int32_t n_nodes = getI32(&buf[16]), n_words = getI32(&buf[20]);
  if (k < 2 || k > 64 || levels < 1 || levels > 10) {
    throw VocabularyError(where + "neither a vins vocabulary (bad magic: not 'VINSVOC') nor the "
                                  "original's binary vocabulary (its header would give k = " +
                          std::to_string(k) + ", L = " + std::to_string(levels) +
                          "; expected k in [2, 64], L in [1, 10])");
  }
  if (n_nodes < 1 || n_words < 1 || n_words > n_nodes) {
    throw VocabularyError(where + "original format: invalid counts (" + std::to_string(n_nodes) +
                          " nodes, " + std::to_string(n_words) + " words)");
  }
  const uint64_t expected = kOriginalHeaderBytes +
                            kOriginalNodeBytes * static_cast<uint64_t>(n_nodes) +
                            kOriginalWordBytes * static_cast<uint64_t>(n_words);
  if (buf.size() != expected) {
    throw VocabularyError(where + "original format: " + std::to_string(n_nodes) + " nodes and " +
                          std::to_string(n_words) + " words need " + std::to_string(expected) +
                          " bytes, the file has " + std::to_string(buf.size()) +
                          (buf.size() < expected ? " (truncated)" : " (trailing bytes)"));
  }
  if (weighting != 0 || scoring != 0) {
    throw VocabularyError(where + "original format: weighting type " + std::to_string(weighting) +
                          " and scoring type " + std::to_string(scoring) +
                          "; only tf-idf (0) with the L1 score (0), the original's, is supported");
  }

  // Nodes, indexed by their file id (0: the root).
  const size_t n = static_cast<size_t>(n_nodes) + 1;
  std::vector<int32_t> parent(n, -1);
  std::vector<double> weight(n, 0.0);
  std::vector<BriefDescriptor> descriptor(n, BriefDescriptor{0, 0, 0, 0});
  std::vector<std::vector<uint32_t>> children(n);
  std::vector<uint8_t> seen(n, 0);
  const unsigned char* p = &buf[kOriginalHeaderBytes];
  for (size_t r = 0; r < static_cast<size_t>(n_nodes); ++r, p += kOriginalNodeBytes) {
    const std::string rec = "original format: node record " + std::to_string(r) + ": ";
    const int32_t id = getI32(p), pid = getI32(p + 4);
    if (id < 1 || id > n_nodes) {
      throw VocabularyError(where + rec + "node id " + std::to_string(id) + " outside [1, " +
                            std::to_string(n_nodes) + "]");
    }
    const size_t i = static_cast<size_t>(id);
    if (seen[i] != 0) throw VocabularyError(where + rec + "node " + std::to_string(id) + " twice");
    seen[i] = 1;
    if (pid < 0 || pid > n_nodes || pid == id) {
      throw VocabularyError(where + rec + "node " + std::to_string(id) + " has parent " +
                            std::to_string(pid));
    }
    parent[i] = pid;
    weight[i] = getF64(p + 8);
    for (int w = 0; w < 4; ++w) descriptor[i][static_cast<size_t>(w)] = getU64(p + 16 + 8 * w);
    children[static_cast<size_t>(pid)].push_back(static_cast<uint32_t>(id));
  }
  // Words.
  std::vector<int32_t> word_of_node(n, -1);
  std::vector<uint8_t> word_seen(static_cast<size_t>(n_words), 0);
  for (size_t r = 0; r < static_cast<size_t>(n_words); ++r, p += kOriginalWordBytes) {
    const std::string rec = "original format: word record " + std::to_string(r) + ": ";
    const int32_t nid = getI32(p), wid = getI32(p + 4);
    if (wid < 0 || wid >= n_words || word_seen[static_cast<size_t>(wid)] != 0) {
      throw VocabularyError(where + rec + "word id " + std::to_string(wid) +
                            " out of range or repeated");
    }
    word_seen[static_cast<size_t>(wid)] = 1;
    if (nid < 1 || nid > n_nodes || word_of_node[static_cast<size_t>(nid)] >= 0) {
      throw VocabularyError(where + rec + "node id " + std::to_string(nid) +
                            " out of range or already a word");
    }
    if (!children[static_cast<size_t>(nid)].empty()) {
      throw VocabularyError(where + rec + "word " + std::to_string(wid) + " is inner node " +
                            std::to_string(nid));
    }
    word_of_node[static_cast<size_t>(nid)] = wid;
  }

  // Renumber: each node's children get consecutive ids (file order) before any grandchild, the
  // subtrees numbered depth first. A node the walk does not reach is not in the root's tree.
  Vocabulary voc;
  voc.k_ = k;
  voc.levels_ = levels;
  voc.num_training_images_ = 0;  // not stored in that format
  voc.format_ = VocabularyFormat::kOriginal;
  voc.nodes_.reserve(n);
  voc.nodes_.emplace_back();  // root
  std::vector<uint32_t> file_id{0};
  file_id.reserve(n);
  std::vector<std::pair<uint32_t, uint32_t>> stack{{0u, 0u}};  // (new id, file id)
  while (!stack.empty()) {
    const auto [new_id, fid] = stack.back();
    stack.pop_back();
    const std::vector<uint32_t>& kids = children[fid];
    if (kids.size() > static_cast<size_t>(k)) {
      throw VocabularyError(where + "original format: node " + std::to_string(fid) + " has " +
                            std::to_string(kids.size()) + " children, more than k = " +
                            std::to_string(k));
    }
    const uint32_t first = static_cast<uint32_t>(voc.nodes_.size());
    for (uint32_t c : kids) {
      if (voc.nodes_.size() >= n) break;  // a cycle: caught by the count below
      Node node;
      node.parent = new_id;
      node.descriptor = descriptor[c];
      if (children[c].empty()) {
        if (word_of_node[c] < 0) {
          throw VocabularyError(where + "original format: leaf node " + std::to_string(c) +
                                " is not a word");
        }
        const double w = weight[c];
        if (!std::isfinite(w) || w < 0.0 || w > std::numeric_limits<float>::max()) {
          throw VocabularyError(where + "original format: word node " + std::to_string(c) +
                                " has weight " + std::to_string(w));
        }
        node.weight = static_cast<float>(w);
      }  // inner nodes: the original ignores their weight; ours are 0
      voc.nodes_.push_back(node);
      file_id.push_back(c);
    }
    // Depth first: push the children in reverse so that the first is expanded first.
    for (uint32_t j = static_cast<uint32_t>(voc.nodes_.size()); j-- > first;) {
      if (!children[file_id[j]].empty()) stack.emplace_back(j, file_id[j]);
    }
  }
  if (voc.nodes_.size() != n) {
    throw VocabularyError(where + "original format: " + std::to_string(n - 1) + " nodes, " +
                          std::to_string(voc.nodes_.size() - 1) +
                          " of them in the root's tree (a cycle or a detached node)");
  }
  const std::string problem = voc.link();
  if (!problem.empty()) throw VocabularyError(where + "original format: invalid tree: " + problem);
  if (voc.word_nodes_.size() != static_cast<size_t>(n_words)) {
    throw VocabularyError(where + "original format: " + std::to_string(n_words) + " words, " +
                          std::to_string(voc.word_nodes_.size()) + " leaves");
  }
  return voc;
}

void Vocabulary::saveOriginal(const std::string& path) const {
  if (nodes_.empty()) {
    throw VocabularyError("Vocabulary::saveOriginal: empty vocabulary (" + path + ")");
  }
  std::vector<unsigned char> buf;
  buf.reserve(kOriginalHeaderBytes + kOriginalNodeBytes * nodes_.size() +
              kOriginalWordBytes * word_nodes_.size());
  putI32(&buf, k_);
  putI32(&buf, levels_);
  putI32(&buf, 0);  // L1_NORM
  putI32(&buf, 0);  // TF_IDF
  putI32(&buf, static_cast<int32_t>(nodes_.size() - 1));
  putI32(&buf, static_cast<int32_t>(word_nodes_.size()));
  for (size_t i = 1; i < nodes_.size(); ++i) {
    const Node& node = nodes_[i];
    putI32(&buf, static_cast<int32_t>(i));
    putI32(&buf, static_cast<int32_t>(node.parent));
    const double w = node.weight;
    uint64_t bits;
    std::memcpy(&bits, &w, sizeof(bits));
    putU64(&buf, bits);
    for (uint64_t d : node.descriptor) putU64(&buf, d);
  }
  for (size_t w = 0; w < word_nodes_.size(); ++w) {
    putI32(&buf, static_cast<int32_t>(word_nodes_[w]));
    putI32(&buf, static_cast<int32_t>(w));
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw VocabularyError("Vocabulary::saveOriginal: cannot open " + path);
  out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  if (!out) throw VocabularyError("Vocabulary::saveOriginal: write failed for " + path);
}

}  // namespace vins::pose_graph

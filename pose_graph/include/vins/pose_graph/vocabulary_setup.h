#pragma once
/// @file
/// @brief Which vocabulary and BRIEF pattern files loop detection uses, shared by the pose_graph
/// node and vins_run.
///
/// The vocabulary file: the caller's override (the node's ~vocabulary_file, vins_run's
/// --vocabulary) when not empty, else the config's `vocabulary_file`, else the first existing of
/// the caller's defaults (the shipped pose_graph/vocabulary/brief_k10L5.bin, in the source tree
/// or installed). Its format is told by its first bytes (Vocabulary::load()).
///
/// The pattern: the config's `brief_pattern_file` when set; else, for a vocabulary in the
/// original's format, `brief_pattern.yml` in the vocabulary's folder (the original keeps both in
/// its support_files/), which must then exist; else the built-in pattern. A vins vocabulary must
/// have been trained with the pattern so chosen (its file records it).
///
/// The original reads neither key: it loads <its package>/../support_files/brief_k10L6.bin and
/// brief_pattern.yml. Pointing `vocabulary_file` at that brief_k10L6.bin is enough here.

#include <memory>
#include <string>
#include <vector>

#include "vins/pose_graph/pose_graph_params.h"
#include "vins/pose_graph/vocabulary.h"

namespace vins::pose_graph {

/// @brief A loaded vocabulary and where it and its pattern came from.
struct VocabularySetup {
  std::shared_ptr<const Vocabulary> vocabulary;  ///< carries its pattern (Vocabulary::pattern())
  std::string vocabulary_path;
  std::string pattern_path;  ///< empty: the built-in pattern
  /// @brief One line for a log: the files, the format and the size.
  std::string describe() const;
};

/// @brief The vocabulary file to load (see the file comment); throws VocabularyError naming what
/// was looked at when none exists.
std::string resolveVocabularyPath(const PoseGraphParams& params, const std::string& override_path,
                                  const std::vector<std::string>& default_paths);

/// @brief Resolves (resolveVocabularyPath()) and loads the vocabulary and its pattern. Throws
/// VocabularyError or BriefPatternError naming the file and the problem.
VocabularySetup loadVocabularySetup(const PoseGraphParams& params,
                                    const std::string& override_path,
                                    const std::vector<std::string>& default_paths);

}  // namespace vins::pose_graph

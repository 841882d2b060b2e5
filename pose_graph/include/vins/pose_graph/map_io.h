#pragma once
/// @file
/// @brief Saving and loading a pose graph with its keyframes' descriptors (paper section VIII-E/F,
/// eq. 22: [i, p_i, q_i, v, p_iv, psi_iv, D(u, v, des)]).
///
/// A map is a folder with two files, both written to a temporary name and renamed into place:
///
/// `pose_graph.txt` (the original's index, authoritative for poses and loops): a first line
/// `# vins pose graph <version> <number of keyframes>`, a second comment line naming the columns,
/// then one line per keyframe, in increasing index, 28 whitespace-separated fields:
///   index t_ns sequence
///   vio_px vio_py vio_pz vio_qw vio_qx vio_qy vio_qz            (VIO pose, map frame)
///   px py pz qw qx qy qz                                        (loop-corrected pose)
///   loop_index                                                  (-1: no loop)
///   loop_px loop_py loop_pz loop_qw loop_qx loop_qy loop_qz loop_yaw_deg   (T_old_query, yaw;
///                                                               identity and 0 without a loop)
///   num_window num_fast                                         (keypoint counts)
/// Doubles are printed with 17 significant digits, so a load gives back the saved bits (rotations
/// as the saved unit quaternion: the matrix rebuilt from it is within 1e-15 of the saved one).
///
/// `keyframes.bin` (the features), little endian:
///   offset 0   8 bytes  magic "VINSPGKF"
///          8   uint32   version (1)
///         12   uint64   briefPatternChecksum() of the descriptors' pattern
///         20   uint32   number of keyframes n
///         24   n records: int32 index, uint32 num_window, uint32 num_fast, uint32 num_points
///                (0 or num_window), then num_window x (float32 u, float32 v, int32 window id,
///                4 x uint64 descriptor), num_fast x (float32 u, float32 v, 4 x uint64
///                descriptor), num_points x 3 float64 (window points in the world of the VIO
///                at the time, x y z)
///   end - 8    uint64   FNV-1a (64 bit) of every byte before it
///
/// loadMap() checks both files (magic, version, pattern, checksum, counts, sizes, that the text and
/// the binary agree, loops to saved keyframes) and throws MapIoError naming the file and the
/// problem; it never aborts.
///
/// A folder holding a map saved by the original VINS-Mono (its `pose_graph.txt` without our first
/// line, plus `<index>_briefdes.dat` and `<index>_keypoints.txt` per keyframe; formats in
/// original_map.cpp and docs/original_files.md) is read by loadOriginalMap(); loadMap() and
/// mapExists() tell the two apart (detectMapFormat()).

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "vins/pose_graph/keyframe_features.h"
#include "vins/pose_graph/pose_graph.h"

namespace vins::pose_graph {

/// @brief A map file that cannot be written or read (the message names the file and why).
class MapIoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr uint32_t kMapFormatVersion = 1;

/// @brief One saved keyframe: its vertex and what loop detection needs of it.
struct MapKeyframe {
  PoseGraphKeyframe pose;
  /// Window and FAST points with descriptors; none for a keyframe LoopClosure dropped from its
  /// database (a vertex only, loaded as one).
  KeyframeFeatures features;
  /// 3-D points of features.window_px (same length) or empty.
  std::vector<Eigen::Vector3d> window_points_w;
};

/// @brief The file names inside a map folder.
std::string mapIndexPath(const std::string& folder);     ///< <folder>/pose_graph.txt
std::string mapFeaturesPath(const std::string& folder);  ///< <folder>/keyframes.bin

/// @brief Writes @p keyframes (increasing index) into @p folder (created when missing), replacing
/// a map there; @p pattern_checksum: briefPatternChecksum() of the tests the descriptors were made
/// with (Vocabulary::patternChecksum()). Throws MapIoError on a write failure or inconsistent
/// keyframes.
void saveMap(const std::string& folder, const std::vector<MapKeyframe>& keyframes,
             uint64_t pattern_checksum = briefPatternChecksum());
/// @brief Reads a map written by saveMap(), whose descriptors must have been made with the tests
/// of @p pattern_checksum, or one saved by the original (loadOriginalMap(); its pattern is not
/// recorded, so not checked). Throws MapIoError (see the file comment).
std::vector<MapKeyframe> loadMap(const std::string& folder,
                                 uint64_t pattern_checksum = briefPatternChecksum());

/// @brief What a map folder holds.
enum class MapFormat {
  kNone,      ///< no map (no pose_graph.txt, or ours without keyframes.bin)
  kVins,      ///< saveMap()'s
  kOriginal,  ///< the original VINS-Mono's
};
/// @brief Tells by the first line of pose_graph.txt: the original's starts with a keyframe index,
/// ours is a comment line (and needs keyframes.bin beside it). An empty pose_graph.txt (the
/// original's with no keyframe) counts as ours, which then reports it as empty.
MapFormat detectMapFormat(const std::string& folder);
/// @brief True when @p folder holds a map of either format.
bool mapExists(const std::string& folder);

/// @brief Reads a map saved by the original VINS-Mono (the file comment of original_map.cpp):
/// per keyframe its index, stamp, VIO and corrected pose, loop and the keypoints with their
/// descriptors (as MapKeyframe::features' FAST points; no window points, which the original does
/// not save); when @p normalized is not null, (*normalized)[i] holds keyframe i's normalized
/// coordinates from the keypoints file. Sequence 0. A loop's relative yaw is recomputed from its
/// relative rotation with our yaw (pose_graph.h; the file's ZYX yaw is checked to be finite only).
/// Throws MapIoError naming the file, the line and the problem; never aborts.
std::vector<MapKeyframe> loadOriginalMap(
    const std::string& folder, std::vector<std::vector<cv::Point2f>>* normalized = nullptr);

}  // namespace vins::pose_graph

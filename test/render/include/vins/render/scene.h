#pragma once
/// @file
/// @brief The synthetic indoor hall of the EuRoC-style sequence generator: walls, floor, ceiling,
/// axis-aligned boxes and vertical pillars, each surface with its own procedural texture, plus
/// optional disc markers for ground-truth tests. Analytic ray casting.
///
/// World frame: z up, floor at z = hall_min.z, origin near the hall centre on the floor.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "vins/render/texture.h"

namespace vins::render {

/// @brief An axis-aligned box standing in the hall.
struct BoxObstacle {
  Eigen::Vector3d min_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_w = Eigen::Vector3d::Zero();
};

/// @brief A vertical cylinder from the floor to the ceiling.
struct Pillar {
  Eigen::Vector2d center_w = Eigen::Vector2d::Zero();  ///< (x, y) of the axis [m]
  double radius_m = 0.2;
};

/// @brief A flat disc decal painted on whatever surface lies in its plane: grey @p inner_grey
/// within @p radius_m of @p center_w, @p ring_grey out to @p ring_radius_m. Evaluated exactly per
/// (sub)sample, so its image is as sharp as the supersampling allows. The marker shows only where
/// the first surface a ray hits is within 1e-4 m of the marker plane, so it is occluded like the
/// surface it is painted on.
struct Marker {
  Eigen::Vector3d center_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_w = Eigen::Vector3d::UnitZ();  ///< normalized by Scene::addMarker
  double radius_m = 0.05;
  double ring_radius_m = 0.12;
  float inner_grey = 0.0f;
  float ring_grey = 255.0f;
};

/// @brief Layout and texture parameters of the hall.
struct SceneParams {
  uint64_t seed = 1;  ///< one seed for the obstacle layout and every texture
  Eigen::Vector3d hall_min_w{-5.0, -4.0, 0.0};  ///< 10 m x 8 m x 4 m
  Eigen::Vector3d hall_max_w{5.0, 4.0, 4.0};
  /// Volume kept free of obstacles (the trajectory lives here).
  Eigen::Vector3d free_min_w{-3.0, -2.5, 0.5};
  Eigen::Vector3d free_max_w{3.0, 2.5, 3.0};
  int num_boxes = 5;                ///< random boxes (fewer if they do not fit)
  int num_pillars = 3;              ///< random pillars (fewer if they do not fit)
  double box_min_side_m = 0.4;
  double box_max_side_m = 1.2;
  double box_min_height_m = 0.4;
  double box_max_height_m = 2.2;
  double pillar_min_radius_m = 0.15;
  double pillar_max_radius_m = 0.3;
  double clearance_m = 0.15;  ///< gap between obstacles, walls and the free volume
  /// Obstacles placed as given (not checked against the free volume), after the random ones.
  std::vector<BoxObstacle> extra_boxes;
  std::vector<Pillar> extra_pillars;
  TextureParams texture;
};

/// @brief The first surface a ray meets.
struct RayHit {
  double range_m = 0.0;  ///< distance along the unit ray
  int surface = -1;      ///< index into the scene's surfaces
  Eigen::Vector3d point_w = Eigen::Vector3d::Zero();
  double u_m = 0.0, v_m = 0.0;  ///< texture coordinates on the surface [m]
  double cos_incidence = 1.0;   ///< |n . d|
  Eigen::Vector3d normal_w = Eigen::Vector3d::UnitZ();  ///< unit surface normal facing the ray
};

/// @brief The hall. Construction generates the layout and all textures (about a second for the
/// default 4 mm texels); afterwards every query is const and thread-safe.
class Scene {
 public:
  /// @brief Throws std::invalid_argument on an empty hall or a non-positive texel size.
  explicit Scene(const SceneParams& params);

  const SceneParams& params() const { return params_; }
  const std::vector<BoxObstacle>& boxes() const { return boxes_; }
  const std::vector<Pillar>& pillars() const { return pillars_; }
  const std::vector<Marker>& markers() const { return markers_; }
  /// @brief Number of textured surfaces (6 hall faces, 6 per box, 1 per pillar).
  int numSurfaces() const { return static_cast<int>(surfaces_.size()); }
  const MipTexture& texture(int surface) const;

  /// @brief Adds a decal (see Marker); the normal is normalized here.
  void addMarker(const Marker& marker);

  /// @brief Casts the ray o + t d (d unit, t > 0) and fills @p hit with the first surface.
  /// Returns false when nothing is hit (only possible from outside the hall).
  bool castRay(const Eigen::Vector3d& o_w, const Eigen::Vector3d& d_w, RayHit* hit) const;
  /// @brief Grey level in [0, 255] at @p hit, texture filtered for a footprint of
  /// @p footprint_m (<= 0: finest level); markers take precedence over the texture.
  float shade(const RayHit& hit, double footprint_m) const;
  /// @brief True when the segment from @p from_w to @p to_w meets no surface before
  /// |to - from| - tol_m, tol_m = 1e-3 m + 1e-4 |to - from| (points on a surface are visible).
  bool isSegmentFree(const Eigen::Vector3d& from_w, const Eigen::Vector3d& to_w) const;

 private:
  enum class Kind { kHallFace, kBoxFace, kPillar };
  struct Surface {
    Kind kind = Kind::kHallFace;
    int index = 0;  ///< hall face or box face (2 axis + side), or pillar index
    Eigen::Vector3d origin_w = Eigen::Vector3d::Zero();  ///< plane faces: texture (0, 0)
    int axis_u = 0, axis_v = 1, axis_n = 2;              ///< plane faces: world axes
    MipTexture texture;
  };

  void placeObstacles();
  void buildSurfaces();
  void fillHit(int surface, double t, const Eigen::Vector3d& o_w, const Eigen::Vector3d& d_w,
               RayHit* hit) const;

  SceneParams params_;
  std::vector<BoxObstacle> boxes_;
  std::vector<Pillar> pillars_;
  std::vector<Marker> markers_;
  std::vector<Surface> surfaces_;
  int first_box_surface_ = 6;
  int first_pillar_surface_ = 6;
};

}  // namespace vins::render

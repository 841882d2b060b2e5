#pragma once
/// @file
/// @brief Edits of a simulated trajectory for the motion fault cases: a stop of the translation
/// (pure rotation) or of the whole motion (hover) in the middle of a preset.

#include <cstdint>

#include "vins/sim/presets.h"

namespace vins::sim {

/// @brief Which parts of the motion a stall stops.
enum class StallKind {
  kTranslation,  ///< the body stays in place and keeps turning (pure rotation about the IMU)
  kAll,          ///< position and orientation both held (a hover without parallax)
};

/// @brief @p traj with a stall: from @p t0_ns the stopped part slows down over @p ramp_s (a
/// raised-cosine time warp, so velocity and acceleration stay continuous), stands still for
/// @p hold_s, speeds up again over @p ramp_s and then continues where it had stopped. The parts
/// not stopped keep their own timing. The result is re-sampled on the preset's knot spacing;
/// it starts where @p traj starts and ends when either part runs out of @p traj (a hover makes it
/// longer by hold + ramp). Throws std::invalid_argument when the stall does not fit in @p traj.
SimTrajectory withStall(const SimTrajectory& traj, StallKind kind, int64_t t0_ns, double hold_s,
                        double ramp_s = 1.0);

/// @brief The warped time of withStall() [s since the start]: how far the stopped part has moved
/// along the original at @p t_s, for a stall at @p t0_s.
double stallWarp(double t_s, double t0_s, double hold_s, double ramp_s);

}  // namespace vins::sim

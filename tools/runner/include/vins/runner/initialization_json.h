#pragma once
/// @brief The offline runner's initialization.json: every successful initialization
/// of a run (vins::estimator::InitializationReport), for scripts/vins_init_report.py.
///
/// Layout: {"format": "vins-initialization-1", "initializations": [report, ...]}, a report
/// holding the struct's fields by name (stamps as integer ns, rotations row-major, quaternions
/// w x y z, "rejection_counts" keyed by initRejectionName) and two windows, "aligned" (right
/// after the visual-inertial alignment) and "optimized" (after the first optimization), each a
/// list of {"t_ns", "p", "q_wxyz", "v", "ba", "bg"} states, oldest first. A state's IMU time is
/// t_ns + td_s.

#include <string>
#include <vector>

#include "vins/estimator/estimator.h"

namespace vins::runner {

/// @brief The file's text for @p reports (oldest first; empty: no initialization).
std::string initializationJson(const std::vector<estimator::InitializationReport>& reports);

}  // namespace vins::runner

// The per-point routine of lk_flow.h compiled for AVX2 (this file only; see lk_flow_kernel.h).
#include "lk_flow_kernel.h"

namespace vins::tracker {

bool lkTrackPointAvx2(const LkLevelView* levels, const LkKernelParams& p, float prev_x,
                      float prev_y, float* out_x, float* out_y) {
  return trackPointImpl(levels, p, prev_x, prev_y, out_x, out_y);
}

}  // namespace vins::tracker

#include "vins/feature_tracker/patch_sampling.h"

#include "patch_sampling_kernel.h"
#include "vins/common/avx2_dispatch.h"

namespace vins::tracker {

void samplePatchPortable(const PatchSampleInput& in, PatchSampleSums* out) {
  samplePatchKernel(in, out);
}

bool patchSamplingHasAvx2() {
#if defined(VINS_HAVE_PATCH_SAMPLING_AVX2)
  return common::cpuHasAvx2();
#else
  return false;
#endif
}

#if !defined(VINS_HAVE_PATCH_SAMPLING_AVX2)
void samplePatchAvx2(const PatchSampleInput& in, PatchSampleSums* out) {
  samplePatchKernel(in, out);  // not built for AVX2: the portable loop, same sums
}
#endif

void samplePatch(const PatchSampleInput& in, PatchSampleSums* out) {
  if (patchSamplingHasAvx2()) {
    samplePatchAvx2(in, out);
  } else {
    samplePatchPortable(in, out);
  }
}

}  // namespace vins::tracker

#include "vins/feature_tracker/patch_sampling.h"

#include "patch_sampling_kernel.h"

namespace vins::tracker {

void samplePatchPortable(const PatchSampleInput& in, PatchSampleSums* out) {
  samplePatchKernel(in, out);
}

bool patchSamplingHasAvx2() {
#if defined(VINS_HAVE_PATCH_SAMPLING_AVX2)
  static const bool has = __builtin_cpu_supports("avx2") != 0;
  return has;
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

// Compiled with -mavx2 (x86-64 only): see patch_sampling_kernel.h for why nothing here is shared.
#define VINS_PATCH_SAMPLING_AVX2 1
#include "patch_sampling_kernel.h"

namespace vins::tracker {

void samplePatchAvx2(const PatchSampleInput& in, PatchSampleSums* out) {
  samplePatchKernel(in, out);
}

}  // namespace vins::tracker

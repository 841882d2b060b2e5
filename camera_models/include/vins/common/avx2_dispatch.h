#pragma once
/// @file
/// @brief Choosing AVX2 code at run time, so that one x86-64 build runs on every processor.
///
/// VINS_CLONES_AVX2 compiles a function twice, for AVX2 and for the x86-64 baseline, and lets the
/// program loader pick the variant the processor runs (GCC's target_clones). For loops the
/// compiler vectorizes: integer operations and IEEE float operations without contraction give
/// the same bits in both. Elsewhere (another architecture or compiler) it is empty and the
/// function is compiled once.
///
/// cpuHasAvx2() is for the hand-written variant in its own file compiled with -mavx2 (the
/// pyramidal LK's, lk_flow_avx2.cpp): true when the processor running this has AVX2 (asked once).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define VINS_CLONES_AVX2 __attribute__((target_clones("avx2", "default")))
#else
#define VINS_CLONES_AVX2
#endif

namespace vins::common {

inline bool cpuHasAvx2() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool has = __builtin_cpu_supports("avx2") != 0;
  return has;
#else
  return false;
#endif
}

}  // namespace vins::common

#pragma once
/// @file
/// @brief VINS_CLONES_AVX2: compile a function twice, for AVX2 and for the x86-64 baseline, and
/// let the program loader pick the variant the processor runs (GCC's target_clones). For loops
/// the compiler vectorizes: integer operations and IEEE float operations without contraction
/// give the same bits in both. Elsewhere (another architecture or compiler) it is empty and the
/// function is compiled once.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define VINS_CLONES_AVX2 __attribute__((target_clones("avx2", "default")))
#else
#define VINS_CLONES_AVX2
#endif

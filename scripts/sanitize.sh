#!/usr/bin/env bash
# The ROS-free core under AddressSanitizer + UndefinedBehaviorSanitizer (gcc): builds it in
# build/asan, runs its ctest, then vins_run on a short generated sequence. Any report fails it:
# UBSan does not recover (-fno-sanitize-recover=all), ASan and LeakSanitizer stop the process.
#   scripts/sanitize.sh [build dir (default build/asan)]
# Environment: JOBS (build jobs, default nproc), CTEST_JOBS (default 2), CTEST_ARGS (extra ctest
# arguments, e.g. "-R vins_input_guard").
set -eo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build/asan}"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
jobs="${JOBS:-$(nproc)}"
# -Wno-maybe-uninitialized: with the sanitizers' instrumentation gcc 12 reports false positives
# inside libstdc++'s <regex> (std::function in regex_automaton.h); -Werror stays on otherwise.
flags="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
flags+=" -Wno-maybe-uninitialized"
# Under ASan Eigen switches to its own aligned malloc (it tests __SANITIZE_ADDRESS__), which
# stores an offset before each block; Ceres (not instrumented) allocates with plain malloc, so a
# matrix made in libceres and freed here (ceres::GradientChecker's ProbeResults) would be freed
# wrongly. glibc's malloc is 16-byte aligned, what Eigen needs without AVX: keep plain malloc.
flags+=" -DEIGEN_MALLOC_ALREADY_ALIGNED=1"

cmake -S "$root" -B "$build" -DVINS_BUILD_ROS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DVINS_WERROR=ON -DVINS_USE_TCMALLOC=OFF -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined"
cmake --build "$build" -j"$jobs"

# Reports go to stderr and end the process with an error (ctest shows them on failure).
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# Sanitized code runs 2-5 times slower: the default time limit of a test goes up accordingly.
status=0
# shellcheck disable=SC2086
ctest --test-dir "$build" --output-on-failure -j"${CTEST_JOBS:-2}" --timeout 3600 ${CTEST_ARGS:-} \
  || status=1

# vins_run end to end on 6 s of the short preset.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/test/sim/vins_sim_generate" --preset short --duration 6 --supersampling 1 \
  --out "$tmp/seq" >"$tmp/generate.log" 2>&1 || { cat "$tmp/generate.log"; status=1; }
if [[ -f "$tmp/seq/vins_config.yaml" ]]; then
  if "$build/tools/vins_run" --config "$tmp/seq/vins_config.yaml" --dataset "$tmp/seq" \
      --out "$tmp/out" --no-progress >"$tmp/run.log" 2>&1; then
    cat "$tmp/run.log"
    echo "sanitize: vins_run clean"
  else
    cat "$tmp/run.log"
    echo "sanitize: vins_run FAILED under the sanitizers"
    status=1
  fi
fi
[[ $status -eq 0 ]] && echo "sanitize: PASS (ctest and vins_run clean under ASan + UBSan)" \
  || echo "sanitize: FAIL"
exit $status

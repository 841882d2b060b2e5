#!/usr/bin/env bash
# The libFuzzer targets of test/fuzz under ASan + UBSan (clang): builds them in build/fuzz, runs
# each for a given time on its seeds (test/fuzz/corpus/<target>/) and minimized regressions
# (test/fuzz/regressions/<target>/) plus the corpus grown by earlier runs (build/fuzz/corpus/),
# prints a table (executions, coverage, new crashes) and exits 1 when a target found a crash, a
# hang, a leak or an out-of-memory (its input is kept in build/fuzz/crashes/<target>/).
#   scripts/fuzz.sh [seconds per target (default 60)]
# Environment: FUZZ_TARGETS (default "fuzz_config fuzz_messages"), JOBS (build jobs, default 2),
# FUZZ_BUILD (default build/fuzz), FUZZ_ARGS (extra libFuzzer flags).
# Needs clang and its libFuzzer runtime: scripts/install_deps.sh --fuzz (`make fuzz` runs it).
set -eo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
seconds="${1:-60}"
[[ "$seconds" =~ ^[0-9]+$ && "$seconds" -gt 0 ]] || { echo "fuzz.sh: seconds must be a positive integer" >&2; exit 2; }
build="${FUZZ_BUILD:-$root/build/fuzz}"
jobs="${JOBS:-2}"
targets=(${FUZZ_TARGETS:-fuzz_config fuzz_messages})

command -v clang++ >/dev/null && \
  ls "$(clang++ -print-runtime-dir 2>/dev/null)"/libclang_rt.fuzzer-*.a >/dev/null 2>&1 || {
  echo "fuzz.sh: clang++ or its libFuzzer runtime is missing: run scripts/install_deps.sh --fuzz" >&2
  exit 2; }

# The cores get coverage instrumentation (fuzzer-no-link) and the sanitizers; the targets link
# libFuzzer (test/fuzz/CMakeLists.txt). EIGEN_MALLOC_ALREADY_ALIGNED: see scripts/sanitize.sh
# (Ceres is not instrumented and frees Eigen blocks with plain free()).
flags="-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=all"
flags+=" -fno-omit-frame-pointer -gline-tables-only -DEIGEN_MALLOC_ALREADY_ALIGNED=1"
mkdir -p "$build"
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=Release -DVINS_USE_TCMALLOC=OFF -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DVINS_BUILD_TESTS=ON -DVINS_BUILD_CORE_TESTS=OFF -DVINS_BUILD_FUZZERS=ON >"$build/cmake.log" 2>&1 \
  || { cat "$build/cmake.log"; exit 1; }
available=()
for t in "${targets[@]}"; do
  if [[ -d "$build/test/fuzz/CMakeFiles/$t.dir" ]]; then
    available+=("$t")
  else
    echo "fuzz.sh: target $t is not configured (fuzz_messages needs ROS): skipped"
  fi
done
[[ ${#available[@]} -gt 0 ]] || { echo "fuzz.sh: no target to run" >&2; exit 2; }
nice -n 10 cmake --build "$build" -j"$jobs" --target "${available[@]}"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# fuzz_config writes its config file into a private folder under TMPDIR (libFuzzer ends with
# _exit, so the folders stay: removed here).
export TMPDIR="$build/tmp"
rm -rf "$TMPDIR"
mkdir -p "$TMPDIR"
trap 'rm -rf "$TMPDIR"' EXIT

status=0
rows=()
for t in "${available[@]}"; do
  corpus="$build/corpus/$t" crashes="$build/crashes/$t" log="$build/$t.log"
  mkdir -p "$corpus" "$crashes"
  before=$(find "$crashes" -type f | sort)
  seeds=()
  for d in "$root/test/fuzz/corpus/$t" "$root/test/fuzz/regressions/$t"; do
    [[ -d "$d" ]] && seeds+=("$d")
  done
  echo "=== $t: ${seconds} s (log: $log) ==="
  # New inputs go to the first folder; the seeds are only read. -timeout: one input may take at
  # most 10 s (a hang is a finding); -rss_limit_mb: 2 GB.
  # shellcheck disable=SC2086
  nice -n 10 "$build/test/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$crashes/" ${FUZZ_ARGS:-} \
    "$corpus" "${seeds[@]}" >"$log" 2>&1 && rc=0 || rc=$?
  found=$(comm -13 <(echo "$before") <(find "$crashes" -type f | sort) | sed '/^$/d')
  new=$(sed '/^$/d' <<<"$found" | wc -l)
  done_line=$(grep -E '^#[0-9]+' "$log" | tail -n 1 || true)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
  cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$done_line")
  ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$done_line")
  corp=$(sed -nE 's/.* corp: ([0-9]+).*/\1/p' <<<"$done_line")
  rows+=("$(printf '%-14s %8s %12s %8s %6s %7s %7s %8s' "$t" "$seconds" "${execs:-?}" "${rate:-?}" \
    "${cov:-?}" "${ft:-?}" "${corp:-?}" "$new")")
  if [[ $rc -ne 0 || $new -gt 0 ]]; then
    status=1
    echo "fuzz.sh: $t FOUND A PROBLEM (exit $rc); input(s) in $crashes:"
    sed 's/^/  /' <<<"$found"
    grep -E '^(==[0-9]+==ERROR|SUMMARY|.*runtime error|.*deadly signal|.*uncaught|.*Timeout|.*out-of-memory)' \
      "$log" | head -n 5 | sed 's/^/  /' || true
    echo "  reproduce: $build/test/fuzz/$t <input>; minimize: $build/test/fuzz/$t -minimize_crash=1 -runs=20000 <input>"
  fi
done
echo
printf '%-14s %8s %12s %8s %6s %7s %7s %8s\n' target seconds executions exec/s cov ft corpus crashes
printf '%s\n' "${rows[@]}"
[[ $status -eq 0 ]] && echo "fuzz: PASS (no crash, hang, leak or sanitizer report)" || echo "fuzz: FAIL"
exit $status

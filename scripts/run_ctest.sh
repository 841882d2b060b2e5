#!/usr/bin/env bash
# run_ctest.sh <label> <build dir>: runs ctest there, keeps its summary for the total.
# run_ctest.sh --total: prints "total: N passed, N failed, N skipped" over the runs so far.
set -o pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ "$1" == "--total" ]]; then
  passed=0 failed=0 skipped=0
  for f in "$root"/build/ctest_*.summary; do
    [[ -f "$f" ]] || continue
    read -r p fl s <"$f"
    passed=$((passed + p)) failed=$((failed + fl)) skipped=$((skipped + s))
  done
  echo "total: ${passed} passed, ${failed} failed, ${skipped} skipped"
  [[ $failed -eq 0 && $passed -gt 0 ]]
  exit
fi
label="$1" dir="$2"
log="$root/build/ctest_${label}.log"
echo "=== ctest ($label build: $dir) ==="
ctest --test-dir "$dir" --output-on-failure -j"${CTEST_JOBS:-2}" --timeout 900 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
# "100% tests passed, 0 tests failed out of 57"
line=$(grep -E 'tests passed, [0-9]+ tests failed out of [0-9]+' "$log" | tail -n 1)
total=$(sed -E 's/.* out of ([0-9]+).*/\1/' <<<"$line")
failed=$(sed -E 's/.*, ([0-9]+) tests failed.*/\1/' <<<"$line")
skipped=$(grep -cE '\*\*\*Skipped' "$log")
if [[ -z "$line" ]]; then total=0 failed=1; fi
echo "$((total - failed - skipped)) $failed $skipped" >"$root/build/ctest_${label}.summary"
exit "$status"

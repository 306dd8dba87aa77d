#!/usr/bin/env bash
# Runs the libFuzzer targets (preset `fuzz`: clang-16, ASan + UBSan) on their seed corpora.
#   scripts/fuzz.sh [--seconds S | --runs N] [TARGET ...]
# --seconds S: each target for S seconds (CI: 20); --runs N: N executions each (the long count of
# the reliability issue: --runs 10000000). Prints executions, speed and corpus size per target;
# exits non-zero at the first crash, leak, timeout (an input taking over 10 s) or out-of-memory
# (over 2 GiB), leaving the input in build-fuzz/artifacts/ for a regression test.
set -euo pipefail
cd "$(dirname "$0")/.."
limit=(-max_total_time=20)
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) limit=(-max_total_time="$2"); shift 2 ;;
    --runs) limit=(-runs="$2"); shift 2 ;;
    -h|--help) sed -n 2,8p "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -eq 0 ] && targets=(envelope ies ldt btf btfc scene lamp_set rlxr osi esmini)
cmake --preset fuzz >/dev/null
cmake --build build-fuzz --parallel "$(nproc)" --target roadlux_fuzz_targets
mkdir -p build-fuzz/artifacts
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# Debian's clang-16 installs the symbolizer as llvm-symbolizer-16 (or the unversioned name).
ASAN_SYMBOLIZER_PATH="$(command -v llvm-symbolizer-16 || command -v llvm-symbolizer || true)"
export ASAN_SYMBOLIZER_PATH
printf '%-10s %12s %10s %8s %8s\n' target executions "exec/s" corpus seconds
for t in "${targets[@]}"; do
  work="build-fuzz/corpus/$t"
  mkdir -p "$work"
  log="build-fuzz/fuzz-$t.log"
  start=$(date +%s)
  # The committed seeds are read, never written; what the fuzzer finds goes to the work folder.
  if ! "build-fuzz/bin/fuzz_$t" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="build-fuzz/artifacts/$t-" "$work" "tests/fuzz/corpus/$t" >"$log" 2>&1; then
    echo "fuzz_$t FAILED; the input is in build-fuzz/artifacts/, the log in $log:" >&2
    grep -E "ERROR|SUMMARY|Test unit written|==[0-9]+==" "$log" | head -20 >&2
    exit 1
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  speed=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  printf '%-10s %12s %10s %8s %8s\n' "$t" "$runs" "$speed" "$(ls "$work" | wc -l)" "$(( $(date +%s) - start ))"
done

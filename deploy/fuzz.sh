#!/usr/bin/env bash
# Runs one fuzz target of tests/fuzz/ for a time (docs/development.md,
# "Sanitizers and fuzzing"):   deploy/fuzz.sh TARGET SECONDS [libFuzzer options...]
# TARGET: wire_samples, model_files, mat_files or journal. Needs the asan
# tree (deploy/sanitize.sh asan). Starts from the target's seed corpus and
# regression inputs (read only: new inputs go to a scratch corpus under
# /tmp, kept with the log); fails (exit 1) on any crash, leak, sanitizer
# report, timeout (10 s per input) or memory blow-up (2 GiB), and leaves the
# input under the scratch folder's crashes/ (copy it into
# tests/fuzz/regressions/TARGET/ with the fix). Prints executions, exec/s
# and coverage.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  echo "usage: deploy/fuzz.sh TARGET SECONDS [libFuzzer options...]" >&2
  exit 2
fi
target=$1
seconds=$2
shift 2
bin=build-asan/tests/fuzz/fuzz_$target
if [ ! -x "$bin" ]; then
  echo "fuzz: $bin is not built (deploy/sanitize.sh asan builds it)" >&2
  exit 2
fi
work=$(mktemp -d "/tmp/ase-fuzz-$target.XXXXXX")
mkdir -p "$work/corpus" "$work/crashes"
dict=()
if [ -f "tests/fuzz/$target.dict" ]; then dict=(-dict="tests/fuzz/$target.dict"); fi
ROOT=$(pwd)
source deploy/sanitizers/env.sh
# A forged length makes a reader ask for more than -rss_limit_mb: libFuzzer
# reports that as a finding (its malloc limit), not the null ASan returns.
export ASAN_OPTIONS="$ASAN_OPTIONS:allocator_may_return_null=1"
status=0
"$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$work/crashes/" "${dict[@]}" "$@" \
  "$work/corpus" "tests/fuzz/corpus/$target" "tests/fuzz/regressions/$target" >"$work/log" 2>&1 || status=$?
runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log")
rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$work/log")
cov=$(grep -E '^#[0-9]+' "$work/log" | tail -1 | grep -oE 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/[0-9]+[a-zA-Z]*' || true)
if [ "$status" -ne 0 ]; then
  echo "fuzz $target: FAILED (exit $status) after ${runs:-?} runs; log and input in $work:" >&2
  grep -E 'ERROR|SUMMARY|Test unit written|deadly signal|uncaught' "$work/log" | head -20 >&2
  exit 1
fi
echo "fuzz $target: ${seconds} s, ${runs} runs, ${rate} exec/s, ${cov} (scratch corpus $work)"

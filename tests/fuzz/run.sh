#!/usr/bin/env bash
# Runs every libFuzzer target of a fuzz build (docs/testing.md) for RUNS inputs each, from the
# seed corpora (the example jobs and scenarios of deploy/, and what fuzz_seeds generates) and the
# regression inputs kept in tests/fuzz/regressions/. Prints per target the inputs run, exec/s
# and the result; exits non-zero if any target found a crash, a leak, a timeout or ran out of
# memory (the input is then in BUILD_DIR/fuzz-artifacts/).
#
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=Release -DTUNER_FUZZ=ON \
#         -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DTUNER_BUILD_BENCHMARKS=OFF
#   cmake --build build-fuzz -j2 --target fuzzers
#   bash tests/fuzz/run.sh build-fuzz 1000000 [TARGET...]
set -uo pipefail
if [ $# -lt 2 ]; then
  echo "usage: run.sh BUILD_DIR RUNS [TARGET...]" >&2
  exit 2
fi
build=$(cd "$1" && pwd)
runs=$2
shift 2
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=$build/bin
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(job_text scenario_text job_spec_sample optimizer_state dds_sample)
fi

seeds=$build/fuzz-seeds
rm -rf "$seeds"
"$bin/fuzz_seeds" "$seeds" "$src" || exit 1
mkdir -p "$seeds/job_text" "$seeds/scenario_text"
cp "$src"/deploy/jobs/*.textproto "$src"/tests/bench/jobs/*.textproto "$seeds/job_text/"
cp "$src"/deploy/scenarios/*.textproto "$seeds/scenario_text/"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
max_len() {
  case $1 in
    job_text | optimizer_state) echo 8192 ;;
    *) echo 4096 ;;
  esac
}

failed=0
printf '%-16s %10s %8s %8s %8s  %s\n' target inputs exec/s seconds corpus result
summary=()
for t in "${targets[@]}"; do
  corpus=$build/fuzz-corpus/$t
  mkdir -p "$corpus" "$build/fuzz-artifacts"
  dirs=("$corpus" "$seeds/$t")
  [ -d "$src/tests/fuzz/regressions/$t" ] && dirs+=("$src/tests/fuzz/regressions/$t")
  log=$build/fuzz-$t.log
  start=$(date +%s)
  "$bin/fuzz_$t" -runs="$runs" -max_len="$(max_len "$t")" -timeout=20 -rss_limit_mb=2048 \
    -malloc_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/$t-" \
    "${dirs[@]}" >"$log" 2>&1
  rc=$?
  secs=$(($(date +%s) - start))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  size=$(ls "$corpus" | wc -l)
  if [ $rc -eq 0 ]; then
    result=ok
  else
    failed=1
    result="FAILED (exit $rc): $(grep -m1 -E 'ERROR: (libFuzzer|AddressSanitizer|LeakSanitizer)|runtime error|fuzz invariant|sample decoding' "$log")"
  fi
  summary+=("$(printf '%-16s %10s %8s %8s %8s  %s' "$t" "${execs:-?}" "${speed:-?}" "$secs" "$size" "$result")")
  echo "${summary[-1]}"
done
if [ $failed -ne 0 ]; then
  echo "fuzzing found problems; logs: $build/fuzz-*.log, inputs: $build/fuzz-artifacts/" >&2
  exit 1
fi
echo "$(( ${#targets[@]} )) passed, 0 failed"

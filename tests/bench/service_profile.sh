#!/usr/bin/env bash
# Where a generation's time goes in the service: a coordinator and one 1-thread worker on this
# machine (a discovery tag of their own), a warm-up job, then perf samples both processes during
# a job of null evaluations (population 50, the paper's objective) and prints, per thread, its CPU
# time per generation and the functions (with what they call) that take the most of it.
# Usage: tests/bench/service_profile.sh [BIN_DIR] [GENERATIONS]   (default build/bin, 2000)
# Needs perf (Debian: linux-perf). Samples are of the cpu-clock software event; call graphs are
# unwound from the binaries' .eh_frame (--call-graph dwarf), so the Release build serves.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${1:-$root/build/bin}"
gens="${2:-2000}"
command -v perf > /dev/null || { echo "perf is not installed (Debian: apt-get install linux-perf)" >&2; exit 2; }
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done; wait 2> /dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
export TUNER_DISCOVERY_TAG="service-profile-$$-$RANDOM"
domain=$((RANDOM % 100 + 120))
job() {
  printf 'name: "null"\nscenario { t_final_s: 0.001 }\nobjective { preset: "paper-itae" }\n' > "$work/$1.txt"
  printf 'optimizer { population: 50 generations: %d seed: 1 }\n' "$2" >> "$work/$1.txt"
}
job warm 500
job measured "$gens"
"$bin/coordinator" --domain "$domain" --store "$work/jobs.sqlite" > "$work/coordinator.log" 2>&1 & pids+=($!)
coord=$!
"$bin/worker" --domain "$domain" --id w0 --threads 1 > "$work/worker.log" 2>&1 & pids+=($!)
worker=$!
tunectl() { "$bin/tunectl" --domain "$domain" --timeout 30 "$@"; }
run_job() { local id; id=$(tunectl submit "$work/$1.txt"); tunectl watch "$id" --quiet > /dev/null; echo "$id"; }
until tunectl workers 2> /dev/null | grep -q w0; do sleep 0.2; done
run_job warm > /dev/null
perf record -F 4999 --call-graph dwarf,16384 -o "$work/perf.data" -p "$coord,$worker" > /dev/null 2>&1 &
rec=$!
sleep 1
id=$(run_job measured)
kill -INT "$rec"; wait "$rec" || true
tunectl result "$id" --json > "$work/result.json"
python3 - "$work/result.json" "$gens" <<'PY'
import json, statistics, sys
h = json.load(open(sys.argv[1]))["history"]["record"]
d = [(h[i]["elapsed_s"] - h[i - 1]["elapsed_s"]) * 1e3 for i in range(2, len(h))]
print(f"measured job: {len(h)} generations, median {statistics.median(d):.3f} ms per generation")
PY
# Samples per thread: 4999 Hz, so samples / 4999 s of CPU; per generation over the measured job
# (the recording also covers about a second of idle before it, which costs next to nothing).
perf report -i "$work/perf.data" --no-children --sort pid,comm --stdio 2> /dev/null | grep -E '^ +[0-9]' > "$work/threads.txt" || true
total=$(perf report -i "$work/perf.data" --stdio 2> /dev/null | grep -m1 -oE 'Samples: [0-9.]+K?' | awk '{print $2}')
echo "samples: $total (4999 Hz)"
echo "CPU per generation, by thread (comm):"
perf report -i "$work/perf.data" --no-children --sort comm --stdio -g none 2> /dev/null | grep -E '^ +[0-9]' | head -8
echo
for comm in coordinator worker; do
  echo "== $comm threads: functions with what they call, share of all samples"
  perf report -i "$work/perf.data" --comm "$comm" --children --sort sym --stdio -g none --percent-limit 1.5 2> /dev/null \
    | grep -E '^ +[0-9]' | cut -c1-140 | head -30
done

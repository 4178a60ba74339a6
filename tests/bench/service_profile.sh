#!/usr/bin/env bash
# Where a generation's time goes in the service: a coordinator and one 1-thread worker on this
# machine (a discovery tag of their own), a warm-up job, then perf samples both processes during
# a job of null evaluations (population 50, the paper's objective) and prints, per thread, its CPU
# time per generation and the functions (with what they call) that take the most of it.
# Usage: tests/bench/service_profile.sh [BIN_DIR] [GENERATIONS]   (default build/bin, 5000)
# Needs perf (Debian: linux-perf). Samples are of the cpu-clock software event; call graphs are
# unwound from the binaries' .eh_frame (--call-graph dwarf), so the Release build serves.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${1:-$root/build/bin}"
gens="${2:-5000}"
command -v perf > /dev/null || { echo "perf is not installed (Debian: apt-get install linux-perf)" >&2; exit 2; }
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done; wait 2> /dev/null || true; [ -n "${KEEP:-}" ] || rm -rf "$work"; }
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
for _ in $(seq 150); do tunectl workers 2> /dev/null | grep -q w0 && break; sleep 0.2; done
tunectl workers 2> /dev/null | grep -q w0 || { echo "the worker did not join; logs:" >&2; cat "$work"/*.log >&2; exit 1; }
run_job warm > /dev/null
perf record -F 1999 --call-graph dwarf,16384 -o "$work/perf.data" -p "$coord,$worker" > /dev/null 2>&1 &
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
set +o pipefail  # the reports below are cut short by head
# 1999 samples a second: a thread's samples / 1999 are its CPU seconds, over the measured job's
# generations (the recording also covers a second of idle before the job, which costs next to
# nothing).
echo "CPU per generation, by thread (Cyclone's threads: recvUC and recv receive, tev sends heartbeats and acknowledgements):"
perf script -i "$work/perf.data" -F comm,pid 2> /dev/null | awk -v coord="$coord" -v gens="$gens" '
  { who = ($2 == coord ? "coordinator" : "worker") " process, thread " $1; n[who]++ }
  END { for (w in n) printf "  %-42s %7.1f us\n", w, n[w] / 1999 / gens * 1e6 }' | sort -t'|' -k1,1
for comm in coordinator worker; do
  echo "== the $comm process's own threads: functions with what they call, share of all samples"
  perf report -i "$work/perf.data" --comm "$comm" --children --sort sym --stdio -g none --percent-limit 1.5 2> /dev/null \
    | grep -E '^ +[0-9]' | cut -c1-140 | head -30
done

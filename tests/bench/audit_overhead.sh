#!/usr/bin/env bash
# What the audits cost (docs/performance.md, "Audits"): one job run on a coordinator with two
# one-thread workers on this machine, with the audits off (--no-audit) and at the default
# fraction, alternately, REPEATS times each. Prints one JSON line per run (mode, elapsed_s,
# evaluations, audited, waived, best_f) and the median elapsed ratio on/off. Its own DDS domain
# ($AUDIT_DOMAIN, default 229) and discovery tag; everything it starts is stopped on exit.
#
#   bash tests/bench/audit_overhead.sh BUILD_BIN_DIR SOURCE_DIR [JOB_FILE] [REPEATS]
set -euo pipefail
BIN=$(cd "${1:?usage: audit_overhead.sh BIN_DIR SOURCE_DIR [JOB] [REPEATS]}" && pwd)
SRC=$(cd "${2:?usage: audit_overhead.sh BIN_DIR SOURCE_DIR [JOB] [REPEATS]}" && pwd)
JOB=${3:-$SRC/tests/bench/jobs/helical-dgwoa-paper.textproto}
REPEATS=${4:-2}
D=${AUDIT_DOMAIN:-229}
export TUNER_DISCOVERY_TAG=audit-$$
WORK=$(mktemp -d)
PIDS=()
stop_all() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  PIDS=()
}
trap 'stop_all; rm -rf "$WORK"' EXIT

one_run() {  # $1: off | on
  local mode=$1 flags=()
  [ "$mode" = off ] && flags=(--no-audit)
  rm -f "$WORK/jobs.sqlite"
  "$BIN/coordinator" --domain "$D" --store "$WORK/jobs.sqlite" "${flags[@]}" > "$WORK/coordinator-$mode.log" 2>&1 &
  PIDS+=($!)
  for w in a b; do
    "$BIN/worker" --domain "$D" --id "$w" --threads 1 > "$WORK/worker-$w.log" 2>&1 &
    PIDS+=($!)
  done
  for _ in $(seq 100); do
    [ "$("$BIN/tunectl" --domain "$D" workers 2>/dev/null | tail -n +2 | wc -l)" = 2 ] && break
    sleep 0.2
  done
  local id
  id=$("$BIN/tunectl" --domain "$D" submit "$JOB")
  "$BIN/tunectl" --domain "$D" watch "$id" > /dev/null 2>&1 || true
  "$BIN/tunectl" --domain "$D" result "$id" --json > "$WORK/result.json"
  python3 - "$mode" "$WORK/result.json" <<'EOF'
import json, sys
r = json.load(open(sys.argv[2]))
get = lambda k, c: r.get(k, r.get(c, 0))  # proto field names, or their JSON camel case
print(json.dumps({"mode": sys.argv[1], "state": r.get("state"), "elapsed_s": get("elapsed_s", "elapsedS"),
                  "evaluations": int(get("evaluations", "evaluations")), "audited": int(get("audited", "audited")),
                  "waived": int(get("audits_waived", "auditsWaived")), "best_f": get("best_f", "bestF")}))
EOF
  stop_all
}

for _ in $(seq "$REPEATS"); do
  one_run off
  one_run on
done | tee "$WORK/runs.jsonl"
python3 - "$WORK/runs.jsonl" <<'EOF'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
off = [r["elapsed_s"] for r in runs if r["mode"] == "off"]
on = [r["elapsed_s"] for r in runs if r["mode"] == "on"]
same = len({r["best_f"] for r in runs}) == 1
print(json.dumps({"median_off_s": statistics.median(off), "median_on_s": statistics.median(on),
                  "overhead_pct": 100 * (statistics.median(on) / statistics.median(off) - 1),
                  "audited_per_run": statistics.median([r["audited"] for r in runs if r["mode"] == "on"]),
                  "same_best_f": same}))
EOF

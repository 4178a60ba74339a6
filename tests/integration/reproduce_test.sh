#!/usr/bin/env bash
# The reproduction pipeline end to end at a toy budget (a test that it works, not a result):
# deploy/reproduce.sh runs every experiment of the plan into a private folder, writes the report
# from that data, runs nothing again when called again, and regenerates the same report from the
# data alone.
#   reproduce_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src="$1" bin="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
args=(--seeds 2 --budget 4x2 --threads 1 --bin "$bin" --data "$work/data" --report "$work/results.md")

bash "$src/deploy/reproduce.sh" "${args[@]}" 2> "$work/first.log"
for e in helical-algorithms helical-pid helical-engineering circular-algorithms square-algorithms helical-ablations robust-vs-single \
         benchmarks-shifted-rotated benchmarks-ablations; do
  [ -d "$work/data/$e" ] || { echo "no data for experiment $e"; exit 1; }
done
# Every quadcopter run keeps its result, its curve and its tuned gains.
for f in "$work"/data/helical-pid/pid-seed01 "$work"/data/robust-vs-single/robust-seed02 \
         "$work"/data/helical-ablations/no-contraction-seed01 "$work"/data/square-algorithms/pso-seed02; do
  for ext in csv curves.csv params; do [ -s "$f.$ext" ] || { echo "missing $f.$ext"; exit 1; }; done
done
# Each arm keeps the job it was tuned with, and the report flies its gains under that job's
# controller: the shipped job's model feed-forward for the default objective's runs.
grep -q 'feedforward: "model"' "$work/data/helical-engineering/dgwoa.job.textproto" || { echo "no job kept for helical-engineering"; exit 1; }
# The example job fixes parameters of its preset: its tuned gains are kept as all 72 values.
grep -q "all 72 values" "$work/data/helical-engineering/dgwoa-seed01.params" ||
  { echo "helical-engineering's gains are not kept whole"; exit 1; }
[ -s "$work/data/helical-algorithms/pso.job.textproto" ] || { echo "no job kept for helical-algorithms"; exit 1; }
report="$work/results.md"
grep -qF 'the controller'"'"'s feed-forward `model`' "$report" || { echo "the report does not name the tuned job's feed-forward"; exit 1; }
for section in "## Summary" "## helical-algorithms" "## circular-algorithms" "## square-algorithms" \
               "## NLPID against linear PID" "## DGWOA's parts on the quadcopter" \
               "## The default objective against the paper's" "### Position integrals: free against off" \
               "## Robust against single-scenario tuning" "## DGWOA's parts on the benchmark functions" \
               "| theta |" "noise: position RMS"; do
  grep -qF "$section" "$report" || { echo "the report lacks '$section'"; exit 1; }
done
# The per-run table: a header and one row per run of every experiment, all with the same columns.
runs=$(( $(find "$work/data" -mindepth 2 -name '*-seed*.csv' ! -name '*.curves.csv' | wc -l) + \
         $(cat "$work"/data/benchmarks-*/*.csv | grep -vc '^problem,') ))
[ "$(($(wc -l < "$work/data/runs.csv") - 1))" = "$runs" ] || { echo "runs.csv has not one row per run ($runs)"; exit 1; }
[ "$(awk -F, '{print NF}' "$work/data/runs.csv" | sort -u | wc -l)" = 1 ] || { echo "runs.csv rows differ in width"; exit 1; }
if grep -q "incomplete" "$report"; then echo "a complete toy plan is reported as incomplete"; exit 1; fi
cp "$report" "$work/first.md"

# Called again, nothing is run: every run is there.
bash "$src/deploy/reproduce.sh" "${args[@]}" 2> "$work/second.log"
if grep -q " seed [0-9]" "$work/second.log"; then echo "a finished run was run again:"; cat "$work/second.log"; exit 1; fi
# From the data alone, the same report.
bash "$src/deploy/reproduce.sh" "${args[@]}" --from-data 2> /dev/null
cmp "$report" "$work/first.md" || { echo "the report from the data differs from the first"; exit 1; }
echo "reproduction pipeline: $(grep -c '^## ' "$report") sections, $(find "$work/data" -name '*.csv' | wc -l) data files"

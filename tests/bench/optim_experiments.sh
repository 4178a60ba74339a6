#!/usr/bin/env bash
# The optimiser experiments of docs/optimizers.md, one command each. Every experiment writes its
# per-seed results (CSV), its comparison table (CSV and Markdown) and the console report to
# docs/data/. Usage:
#   tests/bench/optim_experiments.sh [--threads N] [--seeds N] [--bin DIR] [--out DIR] EXPERIMENT...
# EXPERIMENT: contraction | contraction-certificate | dgwoa-quad | dgwoa-bench | pso-quad |
#             pso-bench | all
# The quadcopter experiments run tests/bench/jobs/helical-dgwoa-paper.textproto (or helical-pso-paper:
# Case 1 with the paper's objective, the job they were measured on) at 20 agents
# x 25 generations; the benchmark ones F1-F23 at 30 x 500 (Mirjalili et al. 2014's protocol).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$root/build/bin" out="$root/docs/data" threads=2 seeds=30
experiments=()
while [ $# -gt 0 ]; do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) experiments+=("$1"); shift ;;
  esac
done
[ ${#experiments[@]} -gt 0 ] || { echo "name an experiment (or all); see --help" >&2; exit 2; }
[ "${experiments[0]}" = all ] && experiments=(contraction contraction-certificate dgwoa-quad pso-quad dgwoa-bench pso-bench)
mkdir -p "$out"

run() {  # run NAME TUNEBENCH-ARGS...
  local name="$1"; shift
  echo "== $name: tunebench $*" >&2
  "$bin/tunebench" "$@" --seeds "$seeds" --quiet \
      --per-seed "$out/$name-per-seed.csv" --summary "$out/$name-summary.csv" \
      --summary-md "$out/$name-summary.md" | tee "$out/$name.txt"
}

quad=(--problem quad --population 20 --generations 25 --threads "$threads" --fail-above 200)
for e in "${experiments[@]}"; do
  case "$e" in
    contraction)
      run contraction-helical "${quad[@]}" --job "$root/tests/bench/jobs/helical-dgwoa-paper.textproto" \
          --variant 'literal=contraction: "literal"' --variant 'guarded=contraction: "guarded"' \
          --variant 'guarded-no-warmup=contraction: "guarded" contraction_warmup: 0' \
          --variant 'off=contraction: "off"' ;;
    contraction-certificate)
      run contraction-helical-certificate "${quad[@]}" \
          --job "$root/tests/bench/jobs/helical-dgwoa-certificate.textproto" \
          --variant 'literal=contraction: "literal"' --variant 'guarded=contraction: "guarded"' \
          --variant 'off=contraction: "off"' ;;
    dgwoa-quad)
      run dgwoa-readings-helical "${quad[@]}" --job "$root/tests/bench/jobs/helical-dgwoa-paper.textproto" \
          --variant 'log=dgwoa_schedule: "log"' --variant 'linear=dgwoa_schedule: "linear"' \
          --variant 'log-leader-mu=dgwoa_schedule: "log-leader-mu"' --variant 'fixed-weights=dgwoa_weights: "fixed"' ;;
    dgwoa-bench)
      run dgwoa-readings-f1-f23 --problem all \
          --variant 'log=algorithm: "dgwoa" dgwoa_schedule: "log"' \
          --variant 'linear=algorithm: "dgwoa" dgwoa_schedule: "linear"' \
          --variant 'log-leader-mu=algorithm: "dgwoa" dgwoa_schedule: "log-leader-mu"' \
          --variant 'fixed-weights=algorithm: "dgwoa" dgwoa_weights: "fixed"' ;;
    pso-quad)
      run pso-velocity-helical "${quad[@]}" --job "$root/tests/bench/jobs/helical-pso-paper.textproto" \
          --variant 'absolute=pso_velocity_limit: "absolute"' --variant 'range=pso_velocity_limit: "range"' ;;
    pso-bench)
      run pso-velocity-f1-f23 --problem all \
          --variant 'absolute=algorithm: "pso" pso_velocity_limit: "absolute"' \
          --variant 'range=algorithm: "pso" pso_velocity_limit: "range"' ;;
    *) echo "unknown experiment '$e'" >&2; exit 2 ;;
  esac
done

#!/usr/bin/env bash
# The reproduction of the paper's claims: runs the experiment plan, one run (algorithm, seed) at a
# time, keeping each run's result in docs/data/repro/PLAN/ as it ends, so an interrupted plan goes on
# where it stopped and a finished run is never run again (its result, convergence curve and tuned
# gains are kept); then writes docs/results.md (or the quick plan's report) and its pictures from
# that data alone.
#
#   deploy/reproduce.sh [--quick] [--from-data] [--threads N] [--bin DIR]
#
#   --quick      the small plan: 5 seeds at 20 x 25, a first look in about a minute
#   --from-data  only regenerate the report from the data already there (nothing is run)
#   --threads N  evaluation threads per run (default: the machine's cores)
#
# The full plan runs at Table 6's budget (population 50, 200 generations): 30 seeds of each
# algorithm on Case 1 (the paper's "helical" case) with the paper's objective (ITAE, eq. 29); and
# the benchmark functions F1-F13 origin-centred and shifted and rotated, 30 seeds each.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/build/bin" plan=full from_data=0 threads="$(nproc)"
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) plan=quick; shift ;;
    --from-data) from_data=1; shift ;;
    --threads) threads="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$plan" in
  full) seeds=30 population=50 generations=200 report="$root/docs/results.md" ;;
  quick) seeds=5 population=20 generations=25 report="$root/docs/data/repro/quick/results.md" ;;
esac
data="$root/docs/data/repro/$plan"
algorithms=(dgwoa gwo pso)
# kind, experiment name, job file (quad) or functions (bench)
experiments=("quad helical-algorithms $root/tests/bench/jobs/helical-dgwoa-paper.textproto"
             "bench benchmarks-shifted-rotated F1,F2,F3,F4,F5,F6,F7,F9,F10,F11,F12,F13,F1sr,F2sr,F3sr,F4sr,F5sr,F6sr,F7sr,F9sr,F10sr,F11sr,F12sr,F13sr")

[ -x "$bin/tunebench" ] || { echo "reproduce.sh: $bin/tunebench is not built (bash deploy/build.sh)" >&2; exit 2; }

if [ "$from_data" = 0 ]; then
  total=$(( ${#experiments[@]} * ${#algorithms[@]} * seeds )) k=0 started=$(date +%s) ran=0
  for e in "${experiments[@]}"; do
    read -r kind name job <<<"$e"
    mkdir -p "$data/$name"
    if [ "$kind" = bench ]; then
      # Benchmark functions at their own protocol (30 agents, 500 iterations): a few seconds per
      # algorithm for every function and seed, kept per algorithm.
      for alg in "${algorithms[@]}"; do
        k=$((k + seeds))
        run="$data/$name/$alg"
        if [ -s "$run.csv" ]; then continue; fi
        printf '[%3d/%d] %s %s, %d seeds\n' "$k" "$total" "$name" "$alg" "$seeds" >&2
        "$bin/tunebench" --problem "$job" --algorithms "$alg" --seeds "$seeds" --threads "$threads" --quiet \
            --per-seed "$run.csv.part" > /dev/null
        mv "$run.csv.part" "$run.csv"
      done
      continue
    fi
    # Seed by seed, every algorithm of a seed in turn: an unfinished plan holds paired runs.
    for seed in $(seq 1 "$seeds"); do
      for alg in "${algorithms[@]}"; do
        k=$((k + 1))
        run="$data/$name/$alg-seed$(printf %02d "$seed")"
        if [ -s "$run.csv" ] && [ -s "$run.curves.csv" ] && [ -s "$run.params" ]; then continue; fi
        # ETA from the runs made in this invocation.
        eta=""
        if [ "$ran" -gt 0 ]; then
          per=$(( ($(date +%s) - started) / ran ))
          eta=" ETA $(( per * (total - k + 1) / 60 )) min"
        fi
        printf '[%3d/%d] %s %s seed %d%s\n' "$k" "$total" "$name" "$alg" "$seed" "$eta" >&2
        "$bin/tunebench" --problem quad --job "$job" --algorithms "$alg" --first-seed "$seed" --seeds 1 \
            --population "$population" --generations "$generations" --threads "$threads" --quiet \
            --per-seed "$run.csv.part" --curves "$run.curves.csv.part" --best-params "$run.params.part" > /dev/null
        # A run counts once its three files are whole: its result, its curve and its tuned gains.
        mv "$run.params.part" "$run.params"
        mv "$run.curves.csv.part" "$run.curves.csv"
        mv "$run.csv.part" "$run.csv"
        ran=$((ran + 1))
      done
    done
  done
fi
mkdir -p "$(dirname "$report")"
cd "$root"
"$bin/tunebench" report --data "${data#"$root"/}" --out "$report" --plan "$plan" --seeds "$seeds"
# The pictures as PNG too, for viewers that do not show SVG.
if command -v rsvg-convert > /dev/null; then
  for svg in "$(dirname "$report")"/img/repro-"$plan"-*.svg; do
    [ -e "$svg" ] && rsvg-convert -b white "$svg" -o "${svg%.svg}.png"
  done
fi
echo "wrote $report" >&2

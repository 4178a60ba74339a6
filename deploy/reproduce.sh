#!/usr/bin/env bash
# The reproduction of the paper's claims: runs the experiment plan, one run (arm, seed) at a time,
# keeping each run's result in docs/data/repro/PLAN/EXPERIMENT/ as it ends, so an interrupted plan
# goes on where it stopped and a finished run is never run again (its result, convergence curve and
# tuned gains are kept); then writes docs/results.md (or the quick plan's report) and its pictures
# from that data alone.
#
#   deploy/reproduce.sh [--quick] [--from-data] [--threads N] [--bin DIR]
#                       [--seeds N] [--budget PxG] [--only NAME] [--data DIR] [--report FILE]
#
#   --quick        the small plan: 5 seeds, every quadcopter experiment at 20 x 25, a first look
#   --from-data    only regenerate the report from the data already there (nothing is run)
#   --threads N    evaluation threads per run (default: the machine's cores)
#   --seeds N      seeds per arm instead of the plan's (a pipeline test)
#   --budget PxG   one population x generations for every quadcopter experiment (a pipeline test)
#   --only NAME    run only experiment NAME (one of those below); the report covers what DIR holds
#   --data DIR     keep the runs in DIR instead of docs/data/repro/PLAN
#   --report FILE  write the report to FILE instead of the plan's
#
# The full plan (30 seeds of every arm):
#   helical-algorithms   DGWOA, GWO, PSO on Case 1, paper objective (eq. 29), Table 6's 50 x 200
#   helical-pid          DGWOA tuning a linear PID on Case 1, paper objective, 50 x 200 (against
#                        helical-algorithms' DGWOA, which tunes the NLPID)
#   helical-engineering  deploy/jobs/helical-dgwoa.textproto as shipped (the default objective, with
#                        Case 3 and a 3 m step as guards, the model feed-forward), DGWOA, 50 x 200,
#                        and the same job with the paper's objective (paper-model): the tuned sets
#                        checked against the paper objective's; both again with x's and y's integral
#                        gains free (xy-integrals, paper-model-xy-integrals: the preset's 36 gains)
#   circular-algorithms  DGWOA, GWO, PSO on Case 2, paper objective, 20 x 50 (reduced budget)
#   square-algorithms    the same on Case 3, 20 x 50 (reduced budget)
#   helical-ablations    DGWOA's parts one at a time on Case 1, paper objective, 20 x 50 (reduced)
#   robust-vs-single     DGWOA on Case 1 alone against deploy/jobs/robust-dgwoa.textproto, default
#                        objective, Table 6's 50 x 200; the report flies both on held-out scenarios
#   benchmarks-*         F1-F13 origin-centred and shifted and rotated, at their own protocol
#                        (30 agents, 500 iterations): the algorithms, and DGWOA's ablations
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/build/bin" plan=full from_data=0 threads="$(nproc)" seeds_arg="" budget_arg="" only="" data="" report=""
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) plan=quick; shift ;;
    --from-data) from_data=1; shift ;;
    --threads) threads="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --seeds) seeds_arg="$2"; shift 2 ;;
    --budget) budget_arg="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --data) data="$2"; shift 2 ;;
    --report) report="$2"; shift 2 ;;
    -h|--help) sed -n '2,35p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$plan" in
  full) seeds=30 table6=50x200 reduced=20x50 default_report="$root/docs/results.md" ;;
  quick) seeds=5 table6=20x25 reduced=20x25 default_report="$root/docs/data/repro/quick/results.md" ;;
esac
[ -n "$seeds_arg" ] && seeds="$seeds_arg"
if [ -n "$budget_arg" ]; then
  [[ "$budget_arg" =~ ^[0-9]+x[0-9]+$ ]] || { echo "reproduce.sh: --budget '$budget_arg' is not PxG (e.g. 20x25)" >&2; exit 2; }
  table6="$budget_arg" reduced="$budget_arg"
fi
data="${data:-$root/docs/data/repro/$plan}"
report="${report:-$default_report}"
jobs="$root/tests/bench/jobs"
functions=F1,F2,F3,F4,F5,F6,F7,F9,F10,F11,F12,F13,F1sr,F2sr,F3sr,F4sr,F5sr,F6sr,F7sr,F9sr,F10sr,F11sr,F12sr,F13sr
# DGWOA's parts, one changed at a time from the project's default (the log schedule of eq. 22 with
# mu = kappa, the adaptive weights of eq. 26, guarded contraction): NAME=optimizer fields.
ablations=('default=algorithm: "dgwoa"'
           'linear-schedule=algorithm: "dgwoa" dgwoa_schedule: "linear"'
           'leader-mu-schedule=algorithm: "dgwoa" dgwoa_schedule: "log-leader-mu"'
           'fixed-weights=algorithm: "dgwoa" dgwoa_weights: "fixed"'
           'literal-contraction=algorithm: "dgwoa" contraction: "literal"'
           'no-contraction=algorithm: "dgwoa" contraction: "off"')

for tool in tunebench reproduce; do
  [ -x "$bin/$tool" ] || { echo "reproduce.sh: $bin/$tool is not built (bash deploy/build.sh)" >&2; exit 2; }
done

# Every quadcopter experiment: NAME BUDGET then its arms, ARM|JOB|FIELDS. An arm without FIELDS is
# an algorithm run as `--algorithms ARM`; with FIELDS it is a named variant of the job's optimiser.
quad_experiments=(
  "helical-algorithms $table6 dgwoa|$jobs/helical-dgwoa-paper.textproto| gwo|$jobs/helical-dgwoa-paper.textproto| pso|$jobs/helical-dgwoa-paper.textproto|"
  "helical-pid $table6 pid|$jobs/helical-pid-paper.textproto|algorithm:\"dgwoa\""
  "helical-engineering $table6 dgwoa|$root/deploy/jobs/helical-dgwoa.textproto| paper-model|$jobs/helical-dgwoa-paper-model.textproto|algorithm:\"dgwoa\" xy-integrals|$jobs/helical-dgwoa-xy-integrals.textproto|algorithm:\"dgwoa\" paper-model-xy-integrals|$jobs/helical-dgwoa-paper-model-xy-integrals.textproto|algorithm:\"dgwoa\""
  "circular-algorithms $reduced dgwoa|$jobs/circular-paper.textproto| gwo|$jobs/circular-paper.textproto| pso|$jobs/circular-paper.textproto|"
  "square-algorithms $reduced dgwoa|$jobs/square-paper.textproto| gwo|$jobs/square-paper.textproto| pso|$jobs/square-paper.textproto|"
  "helical-ablations $reduced ABLATIONS"
  "robust-vs-single $table6 single|$jobs/helical-single.textproto|algorithm:\"dgwoa\" robust|$root/deploy/jobs/robust-dgwoa.textproto|algorithm:\"dgwoa\""
)

run_quad() {  # run_quad NAME BUDGET ARM...
  local name="$1" budget="$2"; shift 2
  local pop="${budget%x*}" gens="${budget#*x}" arms=("$@")
  if [ "${arms[0]}" = ABLATIONS ]; then
    arms=()
    for v in "${ablations[@]}"; do arms+=("${v%%=*}|$jobs/helical-dgwoa-paper.textproto|${v#*=}"); done
  fi
  mkdir -p "$data/$name"
  local total=$(( ${#arms[@]} * seeds )) k=0 ran=0 started
  started=$(date +%s)
  # Seed by seed, every arm of a seed in turn: an unfinished plan holds paired runs.
  for seed in $(seq 1 "$seeds"); do
    for a in "${arms[@]}"; do
      k=$((k + 1))
      local arm="${a%%|*}" rest="${a#*|}"
      local job="${rest%%|*}" fields="${rest#*|}"
      local run
      run="$data/$name/$arm-seed$(printf %02d "$seed")"
      # The job the arm is tuned with, kept beside its runs: the report flies the tuned gains under
      # its controller options.
      [ -s "$data/$name/$arm.job.textproto" ] || cp "$job" "$data/$name/$arm.job.textproto"
      if [ -s "$run.csv" ] && [ -s "$run.curves.csv" ] && [ -s "$run.params" ]; then continue; fi
      local eta=""
      if [ "$ran" -gt 0 ]; then
        eta=" ETA $(( ($(date +%s) - started) * (total - k + 1) / ran / 60 )) min"
      fi
      printf '%s [%3d/%d] %s seed %d, %s%s\n' "$name" "$k" "$total" "$arm" "$seed" "$budget" "$eta" >&2
      local which=(--algorithms "$arm")
      [ -n "$fields" ] && which=(--variant "$arm=$fields")
      "$bin/tunebench" --problem quad --job "$job" "${which[@]}" --first-seed "$seed" --seeds 1 \
          --population "$pop" --generations "$gens" --threads "$threads" --quiet \
          --per-seed "$run.csv.part" --curves "$run.curves.csv.part" --best-params "$run.params.part" > /dev/null
      # A run counts once its three files are whole: its result, its curve and its tuned gains.
      mv "$run.params.part" "$run.params"
      mv "$run.curves.csv.part" "$run.curves.csv"
      mv "$run.csv.part" "$run.csv"
      ran=$((ran + 1))
    done
  done
}

run_bench() {  # run_bench NAME ARM... (ARM is an algorithm, or NAME=FIELDS of a variant)
  local name="$1"; shift
  mkdir -p "$data/$name"
  for a in "$@"; do
    local arm="${a%%=*}" which=(--algorithms "$a")
    [ "$arm" != "$a" ] && which=(--variant "$a")
    local run="$data/$name/$arm"
    if [ -s "$run.csv" ]; then continue; fi
    printf '%s %s: %s, %d seeds\n' "$name" "$arm" "${functions//,/ }" "$seeds" >&2
    "$bin/tunebench" --problem "$functions" "${which[@]}" --seeds "$seeds" --threads "$threads" --quiet \
        --per-seed "$run.csv.part" > /dev/null
    mv "$run.csv.part" "$run.csv"
  done
}

known="benchmarks-shifted-rotated benchmarks-ablations"
for e in "${quad_experiments[@]}"; do known="$known ${e%% *}"; done
if [ -n "$only" ] && ! [[ " $known " == *" $only "* ]]; then
  echo "reproduce.sh: --only '$only' is not one of:$(printf ' %s' $known)" >&2
  exit 2
fi
wanted() { [ -z "$only" ] || [ "$only" = "$1" ]; }
if [ "$from_data" = 0 ]; then
  for e in "${quad_experiments[@]}"; do
    read -r -a words <<<"$e"
    wanted "${words[0]}" && run_quad "${words[@]}"
  done
  wanted benchmarks-shifted-rotated && run_bench benchmarks-shifted-rotated dgwoa gwo pso
  wanted benchmarks-ablations && run_bench benchmarks-ablations "${ablations[@]}"
fi
mkdir -p "$(dirname "$report")"
cd "$root"
shown="$data"
case "$data" in "$root"/*) shown="${data#"$root"/}" ;; esac
"$bin/reproduce" --data "$shown" --out "$report" --plan "$plan" --seeds "$seeds"
# The pictures as PNG too, for viewers that do not show SVG.
if command -v rsvg-convert > /dev/null; then
  for svg in "$(dirname "$report")"/img/repro-"$plan"-*.svg; do
    [ -e "$svg" ] && rsvg-convert -b white "$svg" -o "${svg%.svg}.png"
  done
fi
echo "wrote $report" >&2

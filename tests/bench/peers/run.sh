#!/usr/bin/env bash
# Peers side by side in one run: the same quadcopter tuning problem and budget through
#   - this project's in-process runner (tunebench, and peer_score --run: the same loop, timed) = reference,
#   - pagmo2's generational PSO (pso_gen) with thread_bfe and with member_bfe, and pagmo2's GWO,
#     all calling the project's TuningProblem in process,
#   - Optuna (TPE) with SQLite storage shared by several worker processes,
#   - this service (tunectl run: coordinator + local workers over DDS) with 1 and 2 workers;
# prints one Markdown row per method (ratios against the reference) and writes them as CSV.
#
# Usage: tests/bench/peers/run.sh            (from anywhere; settings through the environment)
#   JOB=FILE          the job whose scenarios, tuning space and objective are used
#                     (default tests/bench/jobs/helical-pso-paper.textproto: Case 1, paper's objective)
#   POPULATION=20 GENERATIONS=25 SEED=1    the budget: POPULATION x GENERATIONS evaluations per method
#   THREADS=2         evaluation slots (threads, processes) of every parallel method
#   OPTUNA_WORKERS=2  Optuna processes sharing the study
#   OPTUNA_TRIALS=N   Optuna's trials in all (default POPULATION x GENERATIONS, the same budget; each
#                     trial costs seconds of storage work on SQLite, so this row takes the longest)
#   DOMAIN=225        first DDS domain of the service runs (one per run: DOMAIN .. DOMAIN+2); the
#                     default lies outside the ranges the tests (10-209) and a bare `tunectl run`
#                     (100-219) pick, and the runs also carry a discovery tag of their own
#   BUILD=DIR         build directory (default build/); configured with -DTUNER_BUILD_PEERS=ON
#   OUT_CSV=FILE      default docs/data/peers.csv
#   KEEP=1            keep the working directory (job files, outputs, logs)
# Installs libpagmo-dev and python3-optuna from Debian when missing (apt-get update first).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)
HERE="$ROOT/tests/bench/peers"
JOB=${JOB:-$ROOT/tests/bench/jobs/helical-pso-paper.textproto}
POPULATION=${POPULATION:-20}
GENERATIONS=${GENERATIONS:-25}
SEED=${SEED:-1}
THREADS=${THREADS:-2}
OPTUNA_WORKERS=${OPTUNA_WORKERS:-2}
DOMAIN=${DOMAIN:-225}
BUILD=${BUILD:-$ROOT/build}
OUT_CSV=${OUT_CSV:-$ROOT/docs/data/peers.csv}
# Debian's interpreter, which python3-optuna installs into (a python3 earlier on PATH may not see it).
PY=${PYTHON:-/usr/bin/python3}

die() { echo "peers: $*" >&2; exit 1; }
for v in POPULATION GENERATIONS SEED THREADS OPTUNA_WORKERS DOMAIN; do
  [[ ${!v} =~ ^[0-9]+$ ]] || die "$v must be a whole number, got '${!v}'"
done
((POPULATION >= 4)) || die "POPULATION must be at least 4 (GWO needs three leaders and a pack), got $POPULATION"
((GENERATIONS >= 2)) || die "GENERATIONS must be at least 2, got $GENERATIONS"
((THREADS >= 1 && OPTUNA_WORKERS >= 1)) || die "THREADS and OPTUNA_WORKERS must be at least 1"
((DOMAIN + 2 <= 230)) || die "DOMAIN must leave room for three domains up to 230 (the tools' limit), got $DOMAIN"
[[ -f $JOB ]] || die "JOB '$JOB' is not a file"
TRIALS=$((POPULATION * GENERATIONS))
OPTUNA_TRIALS=${OPTUNA_TRIALS:-$TRIALS}
[[ $OPTUNA_TRIALS =~ ^[0-9]+$ ]] && ((OPTUNA_TRIALS >= OPTUNA_WORKERS)) ||
  die "OPTUNA_TRIALS must be a whole number of at least OPTUNA_WORKERS, got '$OPTUNA_TRIALS'"
((OPTUNA_TRIALS % OPTUNA_WORKERS == 0)) || die "OPTUNA_TRIALS ($OPTUNA_TRIALS) must divide among OPTUNA_WORKERS ($OPTUNA_WORKERS)"

# ---- Packages (Debian only) and build -------------------------------------------------------
missing=()
for p in libpagmo-dev python3-optuna; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=
  [[ $(id -u) == 0 ]] || SUDO=sudo
  echo "peers: installing ${missing[*]}" >&2
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
"$PY" -c 'import optuna' 2>/dev/null || die "$PY cannot import optuna (set PYTHON to Debian's python3)"

gen=()
[[ -f $BUILD/CMakeCache.txt ]] || gen=(-G Ninja)
mkdir -p "$BUILD"
cmake -S "$ROOT" -B "$BUILD" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release -DTUNER_BUILD_PEERS=ON > "$BUILD/peers-build.log" 2>&1 &&
  cmake --build "$BUILD" -j2 --target peer_score peer_pagmo tunebench tunectl coordinator worker >> "$BUILD/peers-build.log" 2>&1 ||
  { tail -40 "$BUILD/peers-build.log" >&2; die "configuring or building in $BUILD failed (log: $BUILD/peers-build.log)"; }
BIN=$BUILD/bin
for b in peer_score peer_pagmo tunebench tunectl coordinator worker; do
  [[ -x $BIN/$b ]] || die "$BIN/$b was not built"
done

# ---- The job at the bench's budget -------------------------------------------------------------
WORK=$(mktemp -d /tmp/peers-XXXXXX)
cleanup() { [[ ${KEEP:-0} == 1 ]] && echo "peers: kept $WORK" >&2 || rm -rf "$WORK"; }
trap cleanup EXIT
R=$WORK/results
mkdir -p "$R" "$WORK/logs"
# The job file's optimizer message is replaced; everything else (scenarios, space, objective) stays.
make_job() {  # ALGORITHM OUT
  grep -v '^[[:space:]]*optimizer[[:space:]]*{' "$JOB" > "$2"
  echo "optimizer { algorithm: \"$1\" population: $POPULATION generations: $GENERATIONS seed: $SEED }" >> "$2"
}
opt_lines=$(grep -c '^[[:space:]]*optimizer[[:space:]]*{' "$JOB" || true)
((opt_lines == 0)) || { ((opt_lines == 1)) && grep '^[[:space:]]*optimizer[[:space:]]*{' "$JOB" | grep -q '}'; } ||
  die "JOB '$JOB' must have its optimizer message on one line of its own"
make_job pso "$WORK/pso.textproto"
make_job gwo "$WORK/gwo.textproto"

# A private Cyclone discovery tag besides the private domains: nothing else on this machine
# matches the service runs' participants.
TAG="peers-bench-$$-$RANDOM"
sed "s|<LeaseDuration>|<Tag>$TAG</Tag>\n      <LeaseDuration>|" "$ROOT/deploy/cyclonedds-loopback.xml" > "$WORK/cyclonedds.xml"
grep -q "<Tag>$TAG</Tag>" "$WORK/cyclonedds.xml" || die "could not add a discovery tag to the loopback profile"

MANIFEST=$R/manifest.tsv
: > "$MANIFEST"
now() { date +%s.%N; }
record() {  # KEY LABEL PATH KIND SLOTS T0 FILES...
  local key=$1 label=$2 path=$3 kind=$4 slots=$5 t0=$6
  shift 6
  local wall
  wall=$(awk -v a="$(now)" -v b="$t0" 'BEGIN { printf "%.3f", a - b }')
  printf '%s\t%s\t%s\t%s\t%s\t%s' "$key" "$label" "$path" "$kind" "$slots" "$wall" >> "$MANIFEST"
  printf '\t%s' "$@" >> "$MANIFEST"
  printf '\n' >> "$MANIFEST"
  echo "peers: $label: $wall s" >&2
}

echo "peers: $(basename "$JOB") at $POPULATION x $GENERATIONS = $TRIALS evaluations per method, seed $SEED," \
     "$THREADS evaluation slots; machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2

# ---- In-process reference ------------------------------------------------------------------------
t0=$(now)
"$BIN/tunebench" --problem quad --job "$WORK/pso.textproto" --algorithms pso --seeds 1 --first-seed "$SEED" \
  --threads "$THREADS" --per-seed "$R/tunebench-pso.csv" --quiet > "$R/tunebench-pso.txt"
record tunebench-pso "in-process PSO (tunebench)" "optim::Run + thread pool, batch lanes" tunebench "$THREADS" "$t0" \
  inproc-pso "$R/tunebench-pso.csv"

t0=$(now)
"$BIN/peer_score" --job "$WORK/pso.textproto" --run --threads "$THREADS" > "$R/inproc-pso.json"
record inproc-pso "in-process PSO (timed)" "optim::Run + thread pool, batch lanes" inproc "$THREADS" "$t0" "$R/inproc-pso.json"

# One thread: the simulation time of the one-thread service run's candidates.
t0=$(now)
"$BIN/peer_score" --job "$WORK/pso.textproto" --run --threads 1 > "$R/inproc-pso-1t.json"
record inproc-pso-1t "in-process PSO (timed), 1 thread" "optim::Run, serial evaluator, batch lanes" inproc 1 "$t0" "$R/inproc-pso-1t.json"

# ---- This service: coordinator + local workers over DDS ------------------------------------------
# Right after the in-process runs whose simulation time they use, so that the machine has drifted
# least in between.
# Workers time their simulations but do not report that time to clients; the service evaluates
# the in-process runs' candidates (the same f bits, checked in the table's notes), so the
# simulation time of a service run is taken from the in-process run with as many threads.
service() {  # KEY WORKERS THREADS DOMAIN TWIN
  local t0
  t0=$(now)
  "$BIN/tunectl" run "$WORK/pso.textproto" --workers "$2" --threads "$3" --domain "$4" --profile "$WORK/cyclonedds.xml" \
    --logs "$WORK/logs/$1" --json --quiet > "$R/$1.json" 2> "$WORK/logs/$1.stderr" ||
    { cat "$WORK/logs/$1.stderr" >&2; die "tunectl run ($1) failed"; }
  record "$1" "service PSO, $2 worker(s) x $3 thread(s)" "coordinator -> DDS -> workers, batch lanes" service $(($2 * $3)) "$t0" "$5" "$R/$1.json"
}
service service-1x1 1 1 "$DOMAIN" inproc-pso-1t
service "service-1x$THREADS" 1 "$THREADS" $((DOMAIN + 1)) inproc-pso
service "service-${THREADS}x1" "$THREADS" 1 $((DOMAIN + 2)) inproc-pso

t0=$(now)
"$BIN/peer_score" --job "$WORK/gwo.textproto" --run --threads "$THREADS" > "$R/inproc-gwo.json"
record inproc-gwo "in-process GWO (timed)" "optim::Run + thread pool, batch lanes" inproc "$THREADS" "$t0" "$R/inproc-gwo.json"

# ---- pagmo2 --------------------------------------------------------------------------------------
t0=$(now)
"$BIN/peer_pagmo" --job "$WORK/pso.textproto" --algorithm pso_gen --bfe thread --threads "$THREADS" > "$R/pagmo-pso-thread.json"
record pagmo-pso-thread "pagmo pso_gen + thread_bfe" "fitness() per candidate on TBB threads: scalar kernel" pagmo "$THREADS" "$t0" \
  "$R/pagmo-pso-thread.json"

t0=$(now)
"$BIN/peer_pagmo" --job "$WORK/pso.textproto" --algorithm pso_gen --bfe member --threads "$THREADS" > "$R/pagmo-pso-member.json"
record pagmo-pso-member "pagmo pso_gen + member_bfe" "batch_fitness() -> project's thread pool, batch lanes" pagmo "$THREADS" "$t0" \
  "$R/pagmo-pso-member.json"

t0=$(now)
"$BIN/peer_pagmo" --job "$WORK/gwo.textproto" --algorithm gwo --bfe none > "$R/pagmo-gwo.json"
record pagmo-gwo "pagmo gwo" "fitness() one candidate at a time (no bfe in pagmo's gwo): scalar kernel" pagmo 1 "$t0" \
  "$R/pagmo-gwo.json"

# ---- Optuna: one SQLite study, OPTUNA_WORKERS processes -------------------------------------------
t0=$(now)
STORAGE="sqlite:///$WORK/optuna.sqlite"
"$PY" -c 'import optuna, sys; optuna.logging.set_verbosity(optuna.logging.WARNING); optuna.create_study(storage=sys.argv[1], study_name="peers", direction="minimize")' "$STORAGE"
pids=() outs=()
for ((w = 0; w < OPTUNA_WORKERS; ++w)); do
  outs+=("$R/optuna-$w.json")
  "$PY" "$HERE/optuna_worker.py" --scorer "$BIN/peer_score" --job "$WORK/pso.textproto" --storage "$STORAGE" \
    --study peers --trials $((OPTUNA_TRIALS / OPTUNA_WORKERS)) --seed $((SEED + w)) --out "$R/optuna-$w.json" \
    2> "$WORK/logs/optuna-$w.log" &
  pids+=($!)
done
for p in "${pids[@]}"; do
  wait "$p" || { cat "$WORK"/logs/optuna-*.log >&2; die "an Optuna worker failed"; }
done
record optuna "Optuna TPE, $OPTUNA_WORKERS processes, SQLite" "trial -> pipe -> peer_score: scalar kernel" optuna "$OPTUNA_WORKERS" "$t0" \
  "${outs[@]}"

# The reference once more at the end: how far the machine drifted during the run.
t0=$(now)
"$BIN/peer_score" --job "$WORK/pso.textproto" --run --threads "$THREADS" > "$R/inproc-pso-end.json"
record inproc-pso-end "in-process PSO (timed), again at the end" "optim::Run + thread pool, batch lanes" inproc "$THREADS" "$t0" \
  "$R/inproc-pso-end.json"

mkdir -p "$(dirname "$OUT_CSV")"
"$PY" "$HERE/report.py" --manifest "$MANIFEST" --reference inproc-pso --csv "$OUT_CSV"
echo "peers: wrote $OUT_CSV" >&2

#!/usr/bin/env bash
# The controller experiments of docs/model.md, one command each; per-seed results (CSV) and a
# summary (Markdown) go to docs/data/. Usage:
#   tests/bench/controller_experiments.sh [--threads N] [--seeds N] [--budget PxG] [--bin DIR] [--out DIR] EXPERIMENT...
# EXPERIMENT:
#   pid-vs-nlpid     the linear PID space (18 gains) and the NLPID gains (36) tuned on Case 1 by each
#                    algorithm with the default objective, at equal budget;
#   robust-vs-single deploy/jobs/robust-dgwoa.textproto against Case 1 alone, at equal budget, each
#                    seed's tuned set then simulated on the held-out scenarios (Case 1 and Case 3 with
#                    wind and noise): the worst of them is the robustness figure;
#   all
# Default budget 20 x 25 (Table 6's 50 x 200 costs about 20 times as much).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$root/build/bin" out="$root/docs/data" threads=2 seeds=10 budget=20x25
experiments=()
while [ $# -gt 0 ]; do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --budget) budget="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) experiments+=("$1"); shift ;;
  esac
done
[ ${#experiments[@]} -gt 0 ] || { echo "name an experiment (or all); see --help" >&2; exit 2; }
[ "${experiments[0]}" = all ] && experiments=(pid-vs-nlpid robust-vs-single)
pop="${budget%x*}" gens="${budget#*x}"
mkdir -p "$out"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Case 1 alone with the default objective (no guards, no held-out scenarios).
single_job() {  # single_job SPACE FILE
  cat > "$2" <<EOF
name: "helical-$1"
scenario { name: "helical" trajectory { preset: "helical" } }
tuning { preset: "$1" }
optimizer { algorithm: "dgwoa" population: 50 generations: 200 seed: 1 }
EOF
}

# Medians, interquartile ranges and the Vargha-Delaney A12 of per-seed CSVs (column f, and the
# `feasible` column), as a Markdown table.
summarise() {  # summarise TITLE REFERENCE-LABEL LABEL=CSV...
  python3 - "$@" <<'EOF'
import csv, sys
title, ref, pairs = sys.argv[1], sys.argv[2], sys.argv[3:]
def q(v, p):
    v = sorted(v); k = (len(v) - 1) * p; i = int(k)
    return v[i] if i + 1 >= len(v) else v[i] + (v[i + 1] - v[i]) * (k - i)
groups = {}
for p in pairs:
    label, path = p.split('=', 1)
    for row in csv.DictReader(open(path)):
        key = f"{label} {row['algorithm']}"
        groups.setdefault(key, {'f': [], 'feasible': 0})
        groups[key]['f'].append(float(row['f']))
        groups[key]['feasible'] += int(row.get('feasible', 1))
def a12(x, y):  # P(X < Y) + P(X = Y)/2: the chance that a run of x ends lower (better) than one of y
    s = sum((a < b) + 0.5 * (a == b) for a in x for b in y)
    return s / (len(x) * len(y))
print(f"### {title}\n")
print("| group | runs | feasible | median f | IQR | best | worst | A12 vs " + ref + " |")
print("|---|---|---|---|---|---|---|---|")
for key, g in groups.items():
    f = g['f']
    rk = key.replace(key.split(' ')[0], ref, 1)
    a = f"{a12(f, groups[rk]['f']):.2f}" if rk in groups and rk != key else ""
    print(f"| {key} | {len(f)} | {g['feasible']} | {q(f, .5):.4g} | {q(f, .25):.4g}-{q(f, .75):.4g} | "
          f"{min(f):.4g} | {max(f):.4g} | {a} |")
print()
EOF
}

for e in "${experiments[@]}"; do
  case "$e" in
    pid-vs-nlpid)
      for space in nlpid-gains pid; do
        single_job "$space" "$work/$space.textproto"
        "$bin/tunebench" --problem quad --job "$work/$space.textproto" --population "$pop" --generations "$gens" \
            --threads "$threads" --seeds "$seeds" --quiet --per-seed "$out/pid-vs-nlpid-$space-per-seed.csv" >&2
      done
      summarise "NLPID (36 gains) against linear PID (18 gains), Case 1, default objective, $budget, $seeds seeds" \
          nlpid "nlpid=$out/pid-vs-nlpid-nlpid-gains-per-seed.csv" "pid=$out/pid-vs-nlpid-pid-per-seed.csv" \
          | tee "$out/pid-vs-nlpid-summary.md"
      ;;
    robust-vs-single)
      single_job nlpid-gains "$work/single.textproto"
      rows="$out/robust-vs-single-per-seed.csv"
      echo "tuning,seed,f_tuned,feasible,holdout_worst_f,holdout_diverged" > "$rows"
      for s in $(seq 1 "$seeds"); do
        for kind in single robust; do
          job="$work/single.textproto"
          [ "$kind" = robust ] && job="$root/deploy/jobs/robust-dgwoa.textproto"
          "$bin/tunebench" --problem quad --job "$job" --algorithms dgwoa --population "$pop" --generations "$gens" \
              --threads "$threads" --seeds 1 --first-seed "$s" --quiet --per-seed "$work/r.csv" \
              --best-params "$work/$kind-$s.params" >&2
          f=$(python3 -c "import csv;r=list(csv.DictReader(open('$work/r.csv')))[0];print(r['f'],r['feasible'])")
          worst=0 diverged=0
          for h in helical-wind-noise square-wind-noise; do
            set +e
            # quadsim exits 3 for a diverged run, which the JSON's status says too.
            out=$("$bin/quadsim" --scenario "$root/deploy/scenarios/$h.textproto" --params-file "$work/$kind-$s.params" \
                --json | python3 -c "import json,sys;r=json.load(sys.stdin)['result'];print(r['f'],r['status'])")
            rc=$?
            set -e
            [ $rc -ne 0 ] && { echo "quadsim failed on $h" >&2; exit 1; }
            hf="${out% *}"
            worst=$(python3 -c "print(max($worst, $hf))")
            [ "${out#* }" = OK ] || diverged=$((diverged + 1))
          done
          echo "$kind,$s,${f% *},${f#* },$worst,$diverged" >> "$rows"
          echo "$kind seed $s: tuned f ${f% *}, worst held-out f $worst" >&2
        done
      done
      python3 - "$rows" "$budget" <<'EOF' | tee "$out/robust-vs-single-summary.md"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
def med(v):
    v = sorted(v); n = len(v); return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])
g = {k: [float(r['holdout_worst_f']) for r in rows if r['tuning'] == k] for k in ('single', 'robust')}
d = {k: sum(int(r['holdout_diverged']) > 0 for r in rows if r['tuning'] == k) for k in ('single', 'robust')}
a12 = sum((a < b) + 0.5 * (a == b) for a in g['robust'] for b in g['single']) / (len(g['robust']) * len(g['single']))
print(f"### Robust against single-scenario tuning, held-out worst case, DGWOA, {sys.argv[2]}, {len(g['single'])} seeds\n")
print("| tuning | seeds | median worst held-out f | runs with a held-out divergence |")
print("|---|---|---|---|")
for k in ('single', 'robust'):
    print(f"| {k} | {len(g[k])} | {med(g[k]):.4g} | {d[k]} |")
print(f"\nA12 (robust lower than single): {a12:.2f}\n")
EOF
      ;;
    *) echo "unknown experiment '$e'" >&2; exit 2 ;;
  esac
done

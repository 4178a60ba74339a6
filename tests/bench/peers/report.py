#!/usr/bin/env python3
"""Table of the peer-comparison bench (run.sh): one row per method, ratios against the reference.

Reads the manifest run.sh wrote (one tab-separated line per method: key, label, evaluation path,
kind, slots, command wall time in s, then the kind's files), prints a Markdown table and writes
the same rows as CSV.

Definitions (docs/performance.md, "Peers side by side"):
  wall s      the whole command, process start-up included
  run s       the optimisation loop alone, as the method itself times it
  sim s       time inside the project's simulation and objective, summed over threads
  overhead    (slots x run s - sim s) / evaluations: slot time per evaluation not spent simulating
              (optimiser, evaluator, storage, messaging, slots left idle)
  diverged %  evaluations that were infeasible (under the paper's objective: diverged flights,
              which end early and so cost less simulation)
"""
import argparse
import csv
import json
import math
import statistics
import sys


def load_json(path):
    with open(path) as fh:
        return json.load(fh)


def row_timed(files):
    """peer_score --run and peer_pagmo: everything measured by the process itself."""
    r = load_json(files[0])
    return {"evaluations": r["evaluations"], "run_s": r["run_s"], "sim_s": r["sim_s"], "sim_source": "measured",
            "f": r["f"], "feasible": r["feasible"], "infeasible": r["infeasible"]}


def row_tunebench(files, twin):
    with open(files[0]) as fh:
        rec = next(csv.DictReader(fh))
    # tunebench does not time its simulations; the timed twin ran the same loop on the same
    # candidates (checked: the same f bits), so its simulation time is this run's.
    return {"evaluations": int(rec["evaluations"]), "run_s": float(rec["wall_s"]), "sim_s": twin["sim_s"],
            "sim_source": "timed twin", "f": float(rec["f"]), "feasible": rec["feasible"] == "1",
            "infeasible": twin["infeasible"]}


def row_service(files, twin):
    r = load_json(files[0])
    # Workers time their simulations but the service does not report that time to clients; the
    # job evaluates the twin's candidates (checked: the same f bits), so the twin's time is taken.
    # The job record's JSON (protobuf's mapping: 64-bit counts are strings).
    return {"evaluations": int(r["evaluations"]), "run_s": r["elapsed_s"], "sim_s": twin["sim_s"],
            "sim_source": "timed twin", "f": r["best_f"], "feasible": bool(r["has_best"]) and r["best_f"] < 1e6,
            "infeasible": sum(h["infeasible"] for h in r["history"]["record"])}


def row_optuna(files):
    trials, starts, ends = [], [], []
    for path in files:
        w = load_json(path)
        trials += w["trials"]
        starts.append(w["loop_start"])
        ends.append(w["loop_end"])
    best = min(trials, key=lambda t: t["value"])
    by_number = sorted(trials, key=lambda t: t["number"])
    sampling = [t["sampled"] - t["start"] for t in by_number]
    pipe = [t["scored"] - t["sampled"] - t["sim_s"] for t in by_number]
    k = min(10, len(sampling))
    return {"evaluations": len(trials), "run_s": max(ends) - min(starts), "sim_s": sum(t["sim_s"] for t in trials),
            "sim_source": "measured", "f": best["f"], "feasible": best["violation"] == 0,
            "infeasible": sum(1 for t in trials if t["violation"] > 0),
            "note": "per trial: TPE sampling (the suggest calls, each a storage write) median %.0f ms, "
                    "first %d trials %.0f ms, last %d %.0f ms; pipe and scorer around the simulation median %.2f ms"
                    % (1e3 * statistics.median(sampling), k, 1e3 * statistics.median(sampling[:k]), k,
                       1e3 * statistics.median(sampling[-k:]), 1e3 * statistics.median(pipe))}


def fmt(v, digits=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, float):
        return "%.*g" % (digits, v)
    return str(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--manifest", required=True)
    ap.add_argument("--reference", required=True, help="key of the reference row")
    ap.add_argument("--csv", required=True)
    a = ap.parse_args()

    entries = []
    with open(a.manifest) as fh:
        for line in fh:
            if line.strip():
                key, label, path, kind, slots, wall, *files = line.rstrip("\n").split("\t")
                entries.append((key, label, path, kind, int(slots), float(wall), files))
    timed = {e[0]: dict(row_timed(e[6]), method=e[1]) for e in entries if e[3] == "inproc"}
    rows, by_key = [], {}
    for key, label, path, kind, slots, wall, files in entries:
        if kind in ("tunebench", "service"):
            # files: the key of the timed in-process run on the same candidates, then the output
            if files[0] not in timed:
                sys.exit("report.py: row '%s' names '%s', which is no timed in-process run" % (key, files[0]))
            twin = timed[files[0]]
            r = row_tunebench(files[1:], twin) if kind == "tunebench" else row_service(files[1:], twin)
            r["same_bits"] = r["f"] == twin["f"]
            r["twin"] = twin["method"]
        elif kind == "optuna":
            r = row_optuna(files)
        else:
            r = row_timed(files)
        r.update({"key": key, "method": label, "path": path, "kind": kind, "slots": slots, "wall_s": wall})
        r["infeasible_pct"] = 100.0 * r["infeasible"] / r["evaluations"]
        r["sim_ms_per_eval"] = 1e3 * r["sim_s"] / r["evaluations"]
        r["overhead_ms_per_eval"] = 1e3 * (slots * r["run_s"] - r["sim_s"]) / r["evaluations"]
        rows.append(r)
        by_key[key] = r
    if a.reference not in by_key:
        sys.exit("report.py: --reference '%s' is not in the manifest" % a.reference)
    ref = by_key[a.reference]
    for r in rows:
        r["wall_ratio"] = r["wall_s"] / ref["wall_s"]
        r["run_ratio"] = r["run_s"] / ref["run_s"]
        r["evaluations_ratio"] = r["evaluations"] / ref["evaluations"]
        r["overhead_ratio"] = (r["overhead_ms_per_eval"] / ref["overhead_ms_per_eval"]
                               if ref["overhead_ms_per_eval"] > 0 else math.nan)
        r["f_ratio"] = r["f"] / ref["f"]

    cols = ["method", "path", "slots", "evaluations", "evaluations_ratio", "wall_s", "wall_ratio", "run_s", "run_ratio",
            "sim_ms_per_eval", "infeasible_pct", "overhead_ms_per_eval", "overhead_ratio", "f", "f_ratio", "feasible",
            "sim_source", "same_bits"]
    with open(a.csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([("%.6g" % r[c]) if isinstance(r.get(c), float) else r.get(c, "") for c in cols])

    print("| method | evaluation path | slots | evals (/ ref) | wall s (/ ref) | run s (/ ref) | sim ms/eval "
          "| diverged % | overhead ms/eval (/ ref) | final f (/ ref) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| %s | %s | %d | %d (%s) | %s (%s) | %s (%s) | %s | %.0f | %s (%s) | %s (%s)%s |" % (
            r["method"] + (" **ref**" if r is ref else ""), r["path"], r["slots"], r["evaluations"],
            fmt(r["evaluations_ratio"]), fmt(r["wall_s"]), fmt(r["wall_ratio"]), fmt(r["run_s"]),
            fmt(r["run_ratio"]), fmt(r["sim_ms_per_eval"]), r["infeasible_pct"], fmt(r["overhead_ms_per_eval"]),
            fmt(r["overhead_ratio"]), fmt(r["f"], 5), fmt(r["f_ratio"]), "" if r["feasible"] else " (infeasible)"))
    print()
    for r in rows:
        if "same_bits" in r:
            print("- %s: final f %s that of %s (%r); its simulation time is that run's" % (
                r["method"], "has the same bits as" if r["same_bits"] else "DIFFERS from", r["twin"], r["f"]))
        if "note" in r:
            print("- %s: %s" % (r["method"], r["note"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

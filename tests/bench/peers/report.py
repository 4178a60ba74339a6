#!/usr/bin/env python3
"""Table of the peer-comparison bench (run.sh): one row per method, ratios against the reference.

Reads the manifest run.sh wrote (one tab-separated line per method: key, label, evaluation path,
kind, slots, command wall time in s, output files) and prints a Markdown table; writes the same
rows as CSV.

Definitions (docs/performance.md, "Peers side by side"):
  run s       the optimisation loop alone, as the method itself times it (no process start-up)
  sim s       time spent inside the project's simulation and objective, summed over threads
  overhead    (slots x run s - sim s) / evaluations: the slot time per evaluation not spent
              simulating (optimiser, evaluator, storage, messaging, idle slots)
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


def row_inproc(files):
    r = load_json(files[0])
    return {"evaluations": r["evaluations"], "run_s": r["run_s"], "sim_s": r["sim_s"], "sim_source": "measured",
            "f": r["f"], "feasible": r["feasible"]}


def row_pagmo(files):
    r = load_json(files[0])
    return {"evaluations": r["evaluations"], "run_s": r["run_s"], "sim_s": r["sim_s"], "sim_source": "measured",
            "f": r["f"], "feasible": r["feasible"]}


def row_tunebench(files, twin):
    with open(files[0]) as fh:
        rec = next(csv.DictReader(fh))
    # tunebench does not time its simulations; the timed twin ran the same loop on the same
    # candidates (same seed, same f bits), so its simulation time is this run's.
    return {"evaluations": int(rec["evaluations"]), "run_s": float(rec["wall_s"]), "sim_s": twin["sim_s"],
            "sim_source": "timed twin", "f": float(rec["f"]), "feasible": rec["feasible"] == "1"}


def row_service(files, twin):
    r = load_json(files[0])
    # Workers time their simulations but the service does not report that time to clients; the
    # job evaluates the in-process twin's candidates (same f bits), so the twin's time is taken.
    return {"evaluations": r["evaluations"], "run_s": r["elapsed_s"], "sim_s": twin["sim_s"],
            "sim_source": "timed twin", "f": r["best_f"], "feasible": r["best_f"] < 1e6 if r["has_best"] else False}


def row_optuna(files):
    trials, starts, ends = [], [], []
    for path in files:
        w = load_json(path)
        trials += w["trials"]
        starts.append(w["loop_start"])
        ends.append(w["loop_end"])
    best = min(trials, key=lambda t: t["value"])
    sampling = [t["sampled"] - t["start"] for t in trials]
    pipe = [t["scored"] - t["sampled"] - t["sim_s"] for t in trials]
    return {"evaluations": len(trials), "run_s": max(ends) - min(starts), "sim_s": sum(t["sim_s"] for t in trials),
            "sim_source": "measured", "f": best["f"], "feasible": best["violation"] == 0,
            "note": "per trial: TPE sampling (the suggest calls) median %.1f ms, first 10 %.1f ms, last 10 %.1f ms; "
                    "pipe and scorer around the simulation median %.2f ms" % (
                        1e3 * statistics.median(sampling), 1e3 * statistics.median(sampling_by_number(trials)[:10]),
                        1e3 * statistics.median(sampling_by_number(trials)[-10:]), 1e3 * statistics.median(pipe))}


def sampling_by_number(trials):
    return [t["sampled"] - t["start"] for t in sorted(trials, key=lambda t: t["number"])]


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
    ap.add_argument("--twin", required=True, help="key of the timed in-process run the tunebench and service rows use")
    ap.add_argument("--csv", required=True)
    a = ap.parse_args()

    entries = []
    with open(a.manifest) as fh:
        for line in fh:
            if line.strip():
                key, label, path, kind, slots, wall, *files = line.rstrip("\n").split("\t")
                entries.append((key, label, path, kind, int(slots), float(wall), files))
    rows, by_key = [], {}
    for key, label, path, kind, slots, wall, files in entries:
        if kind in ("tunebench", "service"):
            twin = by_key[a.twin]
            r = row_tunebench(files, twin) if kind == "tunebench" else row_service(files, twin)
            r["same_bits"] = r["f"] == twin["f"]
        elif kind == "optuna":
            r = row_optuna(files)
        elif kind == "pagmo":
            r = row_pagmo(files)
        else:
            r = row_inproc(files)
        r.update({"key": key, "method": label, "path": path, "kind": kind, "slots": slots, "wall_s": wall})
        r["sim_ms_per_eval"] = 1e3 * r["sim_s"] / r["evaluations"]
        r["overhead_ms_per_eval"] = 1e3 * (slots * r["run_s"] - r["sim_s"]) / r["evaluations"]
        rows.append(r)
        by_key[key] = r
    ref = by_key[a.reference]
    for r in rows:
        r["wall_ratio"] = r["wall_s"] / ref["wall_s"]
        r["run_ratio"] = r["run_s"] / ref["run_s"]
        r["evaluations_ratio"] = r["evaluations"] / ref["evaluations"]
        r["overhead_ratio"] = r["overhead_ms_per_eval"] / ref["overhead_ms_per_eval"] if ref["overhead_ms_per_eval"] > 0 else math.nan
        r["f_ratio"] = r["f"] / ref["f"]

    cols = ["method", "path", "slots", "evaluations", "evaluations_ratio", "wall_s", "wall_ratio", "run_s", "run_ratio",
            "sim_ms_per_eval", "overhead_ms_per_eval", "overhead_ratio", "f", "f_ratio", "feasible", "sim_source",
            "same_bits"]
    with open(a.csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([("%.6g" % r[c]) if isinstance(r.get(c), float) else r.get(c, "") for c in cols])

    print("| method | evaluation path | slots | evals (/ ref) | wall s (/ ref) | run s (/ ref) | sim ms/eval "
          "| overhead ms/eval (/ ref) | final f (/ ref) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        mark = "" if r["feasible"] else " (infeasible)"
        print("| %s | %s | %d | %d (%s) | %s (%s) | %s (%s) | %s | %s (%s) | %s (%s)%s |" % (
            r["method"] + (" **ref**" if r is ref else ""), r["path"], r["slots"], r["evaluations"],
            fmt(r["evaluations_ratio"]), fmt(r["wall_s"]), fmt(r["wall_ratio"]), fmt(r["run_s"]),
            fmt(r["run_ratio"]), fmt(r["sim_ms_per_eval"]), fmt(r["overhead_ms_per_eval"]),
            fmt(r["overhead_ratio"]), fmt(r["f"], 5), fmt(r["f_ratio"]), mark))
    print()
    for r in rows:
        if "same_bits" in r:
            print("%s: final f %s the timed in-process run's (%r)" % (
                r["method"], "has the same bits as" if r["same_bits"] else "DIFFERS from", r["f"]))
        if "note" in r:
            print("%s: %s" % (r["method"], r["note"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

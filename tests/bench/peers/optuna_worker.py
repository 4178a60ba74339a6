#!/usr/bin/env python3
"""One Optuna worker process of the peer-comparison bench (run.sh).

Several of these share one Optuna study in one SQLite file. Each trial asks TPE for the job's free
vector and scores it with the project's own problem through `peer_score --serve` (one long-lived
process per worker, one line per trial on a pipe), so that a trial's time splits into the
simulation (timed inside peer_score) and Optuna's share (sampling, storage, the pipe).
Optuna handles no constraint here: the trial's value is peer_score's penalised f.
"""
import argparse
import json
import subprocess
import sys
import time

import optuna


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scorer", required=True, help="path of the peer_score executable")
    ap.add_argument("--job", required=True, help="tuning job file")
    ap.add_argument("--storage", required=True, help="Optuna storage URL, e.g. sqlite:///study.sqlite")
    ap.add_argument("--study", required=True, help="study name (created beforehand)")
    ap.add_argument("--trials", type=int, required=True, help="trials this worker runs")
    ap.add_argument("--seed", type=int, required=True, help="seed of this worker's TPE sampler")
    ap.add_argument("--out", required=True, help="JSON file for this worker's trials and times")
    a = ap.parse_args()
    if a.trials < 1:
        sys.exit(f"optuna_worker: --trials must be at least 1, got {a.trials}")

    space = json.loads(subprocess.run([a.scorer, "--job", a.job, "--describe"], check=True,
                                      capture_output=True, text=True).stdout)
    names, lower, upper = space["names"], space["lower"], space["upper"]
    scorer = subprocess.Popen([a.scorer, "--job", a.job, "--serve"], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, bufsize=1)

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # Several processes write one SQLite file: wait for its lock rather than fail.
    storage = optuna.storages.RDBStorage(a.storage, engine_kwargs={"connect_args": {"timeout": 120}})
    study = optuna.load_study(study_name=a.study, storage=storage,
                              sampler=optuna.samplers.TPESampler(seed=a.seed))
    trials = []

    def objective(trial):
        t0 = time.time()
        x = [trial.suggest_float(n, lo, hi) for n, lo, hi in zip(names, lower, upper)]
        t1 = time.time()
        scorer.stdin.write(" ".join(repr(v) for v in x) + "\n")
        line = scorer.stdout.readline()
        if not line:
            raise RuntimeError("peer_score --serve ended early")
        f, violation, penalised, sim_s = (float(v) for v in line.split())
        trials.append({"number": trial.number, "start": t0, "sampled": t1, "scored": time.time(),
                       "f": f, "violation": violation, "value": penalised, "sim_s": sim_s, "x": x})
        return penalised

    t_start = time.time()
    study.optimize(objective, n_trials=a.trials)
    t_end = time.time()
    scorer.stdin.close()
    scorer.wait(timeout=30)
    with open(a.out, "w") as fh:
        json.dump({"seed": a.seed, "loop_start": t_start, "loop_end": t_end, "trials": trials}, fh)


if __name__ == "__main__":
    main()

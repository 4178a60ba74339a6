#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the main job on this machine: a coordinator and two
# local workers on the built-in loopback profile, a short DGWOA retune of the paper's Case 1 under
# the default engineering objective, from a set tuned for the paper's pure ITAE that overshoots the
# guard steps by 26 % (deploy/jobs/first.textproto),
# its progress and its result (the verdict first, then the tuned gains, metrics and convergence
# plot). Each phase says when it starts; the build's own output goes to build/quickstart-build.log.
set -euo pipefail
cd "$(dirname "$0")/.."
phase() { printf '\n==> %s\n' "$*"; }
phase "1/3 installing the packages (deploy/install-deps.sh)"
bash deploy/install-deps.sh
phase "2/3 building (deploy/build.sh; the compiler's output: build/quickstart-build.log)"
mkdir -p build
# Ninja's [done/total] count on one line, everything else to the log.
if ! bash deploy/build.sh 2>&1 | tee build/quickstart-build.log |
  awk '/^\[[0-9]+\/[0-9]+\]/ { printf "\r  compiling %s", $1; fflush() } END { print "" }'; then
  tail -40 build/quickstart-build.log
  echo "quickstart: the build failed; its log: build/quickstart-build.log" >&2
  exit 1
fi
echo "built build/bin/: tunectl coordinator worker dashboard quadsim tunebench, the tests and benchmarks"
phase "3/3 tuning: deploy/jobs/first.textproto from deploy/params/helical-paper-model.txt, 2 local workers"
./build/bin/tunectl run deploy/jobs/first.textproto --workers 2 --start deploy/params/helical-paper-model.txt \
  --plot first-convergence.svg --params-out first-best.params

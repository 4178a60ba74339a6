#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the main job on this machine: a coordinator and two
# local workers on the built-in loopback profile, the quick helical DGWOA job, its progress and
# its result (tuned gains, metrics, convergence plot).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
./build/bin/tunectl run deploy/jobs/quick.textproto --workers 2 --plot quick-convergence.svg \
  --params-out quick-best.params

#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the main job on this machine.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
./build/clients/quadsim --preset helical --params-file deploy/params/helical-nlpid-gains.txt

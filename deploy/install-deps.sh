#!/usr/bin/env bash
# Installs the Debian 12 packages the project builds and runs with (needs root or sudo).
# openssl makes DDS Security credentials; file is what CPack's .deb dependency scan needs;
# systemd brings systemd-analyze, which checks the units.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential cmake ninja-build pkg-config \
  cyclonedds-dev cyclonedds-tools \
  libprotobuf-dev protobuf-compiler \
  libspdlog-dev libcli11-dev libsqlite3-dev libeigen3-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  iproute2 procps \
  openssl file systemd >/dev/null
# The dashboard (HTTP server, its browser test, SVG -> PNG for pictures) and the vendoring of its
# charting library from npm (deploy/vendor-web.sh).
$SUDO apt-get install -y -qq --no-install-recommends \
  libcpp-httplib-dev openssl ca-certificates chromium chromium-driver librsvg2-bin fonts-dejavu-core >/dev/null
# The fuzzing build (docs/testing.md): clang and its libFuzzer and sanitizer runtimes.
$SUDO apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev >/dev/null
if ! command -v npm >/dev/null; then $SUDO apt-get install -y -qq --no-install-recommends npm >/dev/null; fi
echo "dependencies installed"

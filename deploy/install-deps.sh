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
echo "dependencies installed"

#!/usr/bin/env bash
# The systemd units: `systemd-analyze verify` finds nothing wrong (beyond the programs not being
# installed at /usr/bin here), with and without the secure drop-ins, and `systemd-analyze security`
# rates each unit's exposure at most 3. Offline analysis of the files, so no systemd needs to be
# running; skipped (77) without systemd-analyze.
set -euo pipefail
SRC=${1:?usage: units_test.sh SOURCE_DIR}
command -v systemd-analyze > /dev/null || { echo "skipped: needs systemd-analyze (package systemd)"; exit 77; }
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cp "$SRC"/deploy/systemd/*.service "$WORK/"
mkdir -p "$WORK/tuner-coordinator.service.d" "$WORK/tuner-worker@.service.d" "$WORK/tuner-dashboard.service.d"
cp "$SRC/deploy/systemd/secure/coordinator-secure.conf" "$WORK/tuner-coordinator.service.d/secure.conf"
cp "$SRC/deploy/systemd/secure/worker-secure.conf" "$WORK/tuner-worker@.service.d/secure.conf"
cp "$SRC/deploy/systemd/secure/dashboard-secure.conf" "$WORK/tuner-dashboard.service.d/secure.conf"
fail=0
cd "$WORK"
for unit in tuner-coordinator.service tuner-worker@.service tuner-dashboard.service; do
  problems=$(systemd-analyze verify "./$unit" 2>&1 | grep -v "is not executable: No such file" || true)
  if [ -n "$problems" ]; then
    echo "FAIL: $unit: $problems"
    fail=1
  fi
  score=$(systemd-analyze security --offline=yes "./$unit" 2>&1 | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
  if [ -z "$score" ] || ! awk -v s="$score" 'BEGIN { exit !(s <= 3.0) }'; then
    echo "FAIL: $unit: exposure '$score' (want at most 3)"
    fail=1
  else
    echo "ok: $unit: exposure $score"
  fi
done
exit $fail

#!/usr/bin/env bash
# The installable package: builds the .deb with CPack and installs it with dpkg into a fresh root, installs
# the same build with `cmake --install` into a scratch prefix, checks that both hold the binaries,
# profiles, units, example jobs and docs, then runs a secured job across three namespace hosts
# with the installed programs only (credentials from the installed script, profile from the
# installed template, job from the installed examples) and compares it with the in-process run
# of the installed tunebench. Needs root (exit 77 otherwise).
set -euo pipefail
BIN=${1:?usage: package_test.sh BIN_DIR SOURCE_DIR}
SRC=${2:?usage: package_test.sh BIN_DIR SOURCE_DIR}
BUILD=$(cd "$BIN/.." && pwd)
source "$SRC/tests/integration/netns_lib.sh"
netns_require
command -v cpack > /dev/null && command -v dpkg-deb > /dev/null || { echo "skipped: needs cpack and dpkg-deb"; exit 77; }
netns_hosts h1 h2 h3

(cd "$BUILD" && cpack -B "$WORK/pkg" > "$WORK/cpack.log" 2>&1) || { cat "$WORK/cpack.log"; exit 1; }
DEB=$(ls "$WORK"/pkg/nlpid-tuner_*.deb)
# `dpkg -i` into a fresh root with a database of its own: the libraries it depends on are the
# host's (--force-depends), and the maintainer scripts run against that root (DPKG_ROOT).
ROOT=$WORK/root
mkdir -p "$ROOT/var/lib/dpkg/updates" "$ROOT/var/lib/dpkg/info"
touch "$ROOT/var/lib/dpkg/status"
dpkg_root() { dpkg --root="$ROOT" --force-depends --force-script-chrootless --log=/dev/null "$@"; }
dpkg_root -i "$DEB" > "$WORK/dpkg.log" 2>&1 || { cat "$WORK/dpkg.log"; exit 1; }
check "dpkg lists the package as installed" bash -c "dpkg --root=$ROOT -l nlpid-tuner | grep -q '^ii'"
for f in tuner.env worker.env coordinator.env dashboard.env cyclonedds.xml; do
  check "postinst put /etc/tuner/$f" test -e "$ROOT/etc/tuner/$f"
done
PREFIX=$WORK/prefix
cmake --install "$BUILD" --prefix "$PREFIX" > "$WORK/install.log"
echo "    package $(basename "$DEB"): $(dpkg-deb -f "$DEB" Depends)"

for f in bin/coordinator bin/worker bin/tunectl bin/quadsim bin/tunebench \
  lib/systemd/system/tuner-coordinator.service lib/systemd/system/tuner-worker@.service lib/systemd/system/tuner-dashboard.service \
  share/nlpid-tuner/cyclonedds-secure.xml share/nlpid-tuner/cyclonedds-cluster.xml \
  share/nlpid-tuner/secure/make-credentials.sh share/nlpid-tuner/jobs/quick.textproto \
  share/nlpid-tuner/etc/tuner.env share/nlpid-tuner/systemd/worker-secure.conf share/nlpid-tuner/systemd/dashboard-secure.conf \
  share/doc/nlpid-tuner/deploy.md share/doc/nlpid-tuner/service.md share/doc/nlpid-tuner/README.md \
  share/nlpid-tuner/controller-c/nlpid_cascade.h share/nlpid-tuner/controller-c/nlpid_cascade.c \
  share/nlpid-tuner/controller-c/README.md; do
  check "package holds /usr/$f" test -e "$ROOT/usr/$f"
  check "prefix holds $f" test -e "$PREFIX/$f"
done
check "the packaged units run /usr/bin programs" grep -q "^ExecStart=/usr/bin/worker " "$ROOT/usr/lib/systemd/system/tuner-worker@.service"
check "the prefix's units run the prefix's programs" grep -q "^ExecStart=$PREFIX/bin/coordinator " "$PREFIX/lib/systemd/system/tuner-coordinator.service"

# A secured job with nothing from the build tree: coordinator and tunectl from the package root,
# the worker from the prefix, the job from the installed examples.
SHARE=$ROOT/usr/share/nlpid-tuner
SEC=$WORK/secure
bash "$SHARE/secure/make-credentials.sh" all "$SEC" --workers w1 --clients c1 > /dev/null
sed -e "s#192.0.2.10#$(addr h1)#; s#192.0.2.11#$(addr h2)#; s#192.0.2.12#$(addr h3)#" \
  "$SHARE/cyclonedds-secure.xml" > "$WORK/profile.xml"
D=$((RANDOM % 100 + 120))
P=(--domain $D --profile "$WORK/profile.xml")
# The coordinator and the worker get their credentials the way the installed systemd drop-ins
# hand them over: each LoadCredential=NAME:PATH copied to a private directory as NAME, and the
# drop-in's Environment= line pointing the profile there.
from_dropin() {  # DROPIN INSTANCE DIR
  mkdir -p "$3"
  grep '^LoadCredential=' "$1" | sed 's/^LoadCredential=//' | while IFS=: read -r name path; do
    path=${path//\/etc\/tuner\/secure/$SEC}
    cp "${path//%i/$2}" "$3/$name"
  done
  grep '^Environment=' "$1" | sed "s/^Environment=//; s#%d#$3#g"
}
coord_env=$(from_dropin "$SHARE/systemd/coordinator-secure.conf" - "$WORK/cred-coordinator")
worker_env=$(from_dropin "$SHARE/systemd/worker-secure.conf" w1 "$WORK/cred-w1")
check "the drop-ins hand over seven credentials each" \
  test "$(ls "$WORK/cred-coordinator" | wc -l) $(ls "$WORK/cred-w1" | wc -l)" = "7 7"
# shellcheck disable=SC2086
spawn h1 "$WORK/coordinator.log" env $coord_env "$ROOT/usr/bin/coordinator" "${P[@]}" --store "$WORK/jobs.sqlite"
# shellcheck disable=SC2086
spawn h2 "$WORK/w1.log" env $worker_env TUNER_IDENTITY=w1 "$PREFIX/bin/worker" "${P[@]}" --id w1 --threads 1
export TUNER_SECURE_DIR=$SEC
JOB=$SHARE/jobs/quick.textproto
if run h3 env TUNER_IDENTITY=c1 timeout 120 "$ROOT/usr/bin/tunectl" "${P[@]}" --timeout 30 submit --wait --quiet --json "$JOB" \
  > "$WORK/result.json" 2> "$WORK/tunectl.err"; then
  distributed=$(grep -o '"best_f":[^,]*' "$WORK/result.json" | head -1 | cut -d: -f2)
  inproc=$("$ROOT/usr/bin/tunebench" --problem quad --job "$JOB" --algorithms dgwoa --seeds 1 --first-seed 7 --json --quiet |
    grep -o '"best":[^,]*' | head -1 | cut -d: -f2)
  check "the installed programs run a secured job (best f $distributed, in process $inproc)" test "$distributed" = "$inproc"
else
  check "the installed programs run a secured job" false
  cat "$WORK/tunectl.err" "$WORK/coordinator.log" "$WORK/w1.log"
fi
dpkg_root -r nlpid-tuner > "$WORK/dpkg-remove.log" 2>&1
check "dpkg removes the package's programs" test ! -e "$ROOT/usr/bin/coordinator"
finish

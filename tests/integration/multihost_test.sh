#!/usr/bin/env bash
# Three "hosts" in network namespaces of this test's own (a coordinator and two workers, each with
# its own address on a private bridge), DDS discovery across them with a unicast profile, one job
# run end to end and compared with the in-process run of the same job. Needs root and iproute2;
# exits 77 (skipped) without them. Everything it creates is removed on exit.
set -euo pipefail
BIN=${1:?usage: multihost_test.sh BIN_DIR SOURCE_DIR}
SRC=${2:?usage: multihost_test.sh BIN_DIR SOURCE_DIR}
if [ "$(id -u)" != 0 ] || ! command -v ip >/dev/null; then
  echo "skipped: needs root and iproute2"
  exit 77
fi
TAG=t$$
NET=10.231.$((RANDOM % 200 + 20))
WORK=$(mktemp -d)
HOSTS="h1 h2 h3"
pids=()
cleanup() {
  set +e
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  { wait; } 2>/dev/null
  for h in $HOSTS; do ip netns del "$TAG-$h" 2>/dev/null; done
  ip netns del "$TAG-br" 2>/dev/null
  rm -rf "$WORK"
}
trap cleanup EXIT
if ! ip netns add "$TAG-br" 2>/dev/null; then
  echo "skipped: cannot create network namespaces here"
  exit 77
fi
ip -n "$TAG-br" link add br0 type bridge
ip -n "$TAG-br" link set br0 up
i=1
for h in $HOSTS; do
  ip netns add "$TAG-$h"
  ip link add "v$TAG$i" type veth peer name "b$TAG$i"
  ip link set "v$TAG$i" netns "$TAG-$h"
  ip link set "b$TAG$i" netns "$TAG-br"
  ip -n "$TAG-br" link set "b$TAG$i" master br0 up
  ip -n "$TAG-$h" link set "v$TAG$i" name eth0
  ip -n "$TAG-$h" addr add "$NET.$i/24" dev eth0
  ip -n "$TAG-$h" link set eth0 up
  ip -n "$TAG-$h" link set lo up
  i=$((i + 1))
done
cat > "$WORK/profile.xml" <<XML
<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">
  <General><Interfaces><NetworkInterface name="eth0"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
    <Peers><Peer address="$NET.1"/><Peer address="$NET.2"/><Peer address="$NET.3"/></Peers>
    <LeaseDuration>2s</LeaseDuration></Discovery>
</Domain></CycloneDDS>
XML
D=$((RANDOM % 100 + 120))
run() { local h=$1; shift; ip netns exec "$TAG-$h" "$@"; }
# In the background, `ip netns exec` execs the program, so $! is the program itself.
spawn() { local h=$1; shift; ip netns exec "$TAG-$h" "$@" & pids+=($!); }
spawn h1 "$BIN/coordinator" --domain $D --profile "$WORK/profile.xml" --store "$WORK/jobs.sqlite" > "$WORK/coordinator.log" 2>&1
spawn h2 "$BIN/worker" --domain $D --profile "$WORK/profile.xml" --id host2 --threads 1 > "$WORK/w2.log" 2>&1
spawn h3 "$BIN/worker" --domain $D --profile "$WORK/profile.xml" --id host3 --threads 1 > "$WORK/w3.log" 2>&1
JOB="$SRC/deploy/jobs/quick.textproto"
if ! run h1 timeout 120 "$BIN/tunectl" --domain $D --profile "$WORK/profile.xml" --timeout 30 submit --wait --quiet --json "$JOB" > "$WORK/result.json" 2> "$WORK/tunectl.err"; then
  echo "FAIL: the job did not complete across namespaces"
  cat "$WORK/tunectl.err" "$WORK/coordinator.log" "$WORK/w2.log" "$WORK/w3.log"
  exit 1
fi
distributed=$(grep -o '"best_f":[^,]*' "$WORK/result.json" | head -1 | cut -d: -f2)
inproc=$("$BIN/tunebench" --problem quad --job "$JOB" --algorithms dgwoa --seeds 1 --first-seed 7 --json --quiet |
  grep -o '"best":[^,]*' | head -1 | cut -d: -f2)
workers=$(run h1 "$BIN/tunectl" --domain $D --profile "$WORK/profile.xml" workers)
echo "$workers"
echo "distributed best f $distributed, in-process $inproc"
fail=0
[ "$distributed" = "$inproc" ] || { echo "FAIL: results differ"; fail=1; }
for w in host2 host3; do
  evals=$(echo "$workers" | awk -v w=$w '$1 == w {print $6}')
  [ -n "$evals" ] && [ "$evals" -gt 0 ] || { echo "FAIL: worker $w did not evaluate"; fail=1; }
done
if [ $fail = 0 ]; then echo "1 passed, 0 failed"; else echo "0 passed, 1 failed"; fi
exit $fail

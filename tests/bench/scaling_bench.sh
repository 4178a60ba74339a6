#!/usr/bin/env bash
# Scaling with many workers across hosts (docs/performance.md, "Scaling with many workers").
# Makes five "hosts" in network namespaces of its own on a private bridge: `hub` runs the
# coordinator, the benchmark's client and the local half of the workers; r1-r4 run the other
# half (N / 2, rounded down, round-robin). Then runs build/bin/scaling_bench in the hub for each
# worker count, and removes every namespace and process on exit, whatever happened.
#
#   bash tests/bench/scaling_bench.sh BUILD_BIN_DIR SOURCE_DIR [scaling_bench options]
#
# Default options: --workers 1,2,4,8,16,32,64 --populations 64,256,1024 --generations 6
# --sleep-ms 10 --even-split; options given are passed on after them (later ones win). Needs root
# and iproute2; exits 77 otherwise. DDS domain $SCALING_DOMAIN (default 230) and a discovery tag
# of this run's own; SCALING_DISCOVERY chooses the discovery profile (below).
set -euo pipefail
BIN=$(cd "${1:?usage: scaling_bench.sh BIN_DIR SOURCE_DIR [options]}" && pwd)
SRC=$(cd "${2:?usage: scaling_bench.sh BIN_DIR SOURCE_DIR [options]}" && pwd)
shift 2
source "$SRC/tests/integration/netns_lib.sh"
# Namespaces, veths and the bridge of this run are named scl<pid>-*.
TAG=scl$$
export TUNER_DISCOVERY_TAG=scale-$$
netns_require
scaling_cleanup() {
  set +e
  # Whatever still runs in these namespaces was started by this script (or by the benchmark it
  # started): end it by pid before the namespaces go.
  for ns in "$TAG-hub" "$TAG-r1" "$TAG-r2" "$TAG-r3" "$TAG-r4"; do
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -TERM "$p" 2>/dev/null; done
  done
  sleep 0.5
  for ns in "$TAG-hub" "$TAG-r1" "$TAG-r2" "$TAG-r3" "$TAG-r4"; do
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -KILL "$p" 2>/dev/null; done
  done
  netns_cleanup
}
trap scaling_cleanup EXIT
trap 'exit 130' INT TERM
netns_hosts hub r1 r2 r3 r4

# Discovery: SCALING_DISCOVERY=multicast (default) finds participants by multicast SPDP on the
# bridge, data unicast; =unicast uses the cluster profile of deploy/ as it is (a peer list, every
# participant index probed on every peer), with room for the hub's 34 participants (coordinator,
# 32 local workers, the benchmark's client). Both with the 2-s leases of deploy/'s profiles, or
# SCALING_LEASE (a Cyclone duration, e.g. 10s).
case "${SCALING_DISCOVERY:-multicast}" in
  multicast)
    cat > "$WORK/profile.xml" <<XML
<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">
  <General><Interfaces><NetworkInterface name="eth0" multicast="true"/></Interfaces><AllowMulticast>spdp</AllowMulticast></General>
  <Discovery><LeaseDuration>${SCALING_LEASE:-2s}</LeaseDuration></Discovery>
</Domain></CycloneDDS>
XML
    ;;
  unicast)
    peers=""
    for h in $HOSTS; do peers="$peers<Peer address=\"$(addr "$h")\"/>"; done
    cat > "$WORK/profile.xml" <<XML
<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">
  <General><Interfaces><NetworkInterface name="eth0"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
    <Peers>$peers</Peers><LeaseDuration>${SCALING_LEASE:-2s}</LeaseDuration></Discovery>
</Domain></CycloneDDS>
XML
    ;;
  *) echo "SCALING_DISCOVERY must be multicast or unicast" >&2; exit 2 ;;
esac

# In the background with `wait`, so that a signal to this script is handled at once (bash runs
# traps only between foreground commands) and the EXIT trap ends everything in the namespaces.
run hub "$BIN/scaling_bench" --bin "$BIN" --profile "$WORK/profile.xml" --domain "${SCALING_DOMAIN:-230}" \
  --label "${SCALING_DISCOVERY:-multicast}-lease-${SCALING_LEASE:-2s}" --hub "$TAG-hub" --remote "$TAG-r1,$TAG-r2,$TAG-r3,$TAG-r4" --logs "$WORK/logs" \
  --workers 1,2,4,8,16,32,64 --populations 64,256,1024 --generations 6 --sleep-ms 10 --even-split "$@" &
bench=$!
wait "$bench"

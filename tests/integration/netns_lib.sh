# Shared by the namespace tests: "hosts" in network namespaces of the test's own, each with an
# eth0 on a private bridge, started programs tracked by pid, links cut and restored at the
# bridge, and everything removed on exit. Source it, then call netns_require and netns_hosts.
#
#   netns_require                 exit 77 (skipped) unless root with iproute2 and namespaces
#   netns_hosts h1 h2 ...         make the hosts; host i gets address $NET.i
#   addr h                        a host's address
#   run h CMD...                  run in a host (foreground)
#   spawn h LOG CMD...            start in a host in the background; $LAST_PID is the program
#   link_down h / link_up h       cut / restore a host's link (its port on the bridge)
#   write_profile FILE [SECDIR]   a unicast profile naming every host as a peer; with SECDIR,
#                                 the secure profile template of deploy/ pointed at SECDIR
#   wait_for SECONDS CMD...       poll CMD until it succeeds (bounded); returns its status

TAG=t$$
NET=10.$((RANDOM % 50 + 200)).$((RANDOM % 200 + 20))
WORK=$(mktemp -d)
HOSTS=""
pids=()

netns_cleanup() {
  set +e
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  { wait; } 2>/dev/null
  for h in $HOSTS; do ip netns del "$TAG-$h" 2>/dev/null; done
  ip netns del "$TAG-br" 2>/dev/null
  if [ "${KEEP_WORK:-0}" = 1 ]; then echo "work directory kept: $WORK"; else rm -rf "$WORK"; fi
}

netns_require() {
  if [ "$(id -u)" != 0 ] || ! command -v ip >/dev/null; then
    echo "skipped: needs root and iproute2"
    exit 77
  fi
  trap netns_cleanup EXIT
  if ! ip netns add "$TAG-br" 2>/dev/null; then
    echo "skipped: cannot create network namespaces here"
    exit 77
  fi
  ip -n "$TAG-br" link add br0 type bridge
  ip -n "$TAG-br" link set br0 up
}

host_index() {
  local i=1 h
  for h in $HOSTS; do
    if [ "$h" = "$1" ]; then echo $i; return; fi
    i=$((i + 1))
  done
  echo "netns_lib: no host '$1'" >&2
  exit 1
}

netns_hosts() {
  local i=1 h
  HOSTS="$*"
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
}

addr() { echo "$NET.$(host_index "$1")"; }
run() { local h=$1; shift; ip netns exec "$TAG-$h" "$@"; }
# In the background, `ip netns exec` execs the program, so $! is the program itself.
spawn() {
  local h=$1 log=$2
  shift 2
  ip netns exec "$TAG-$h" "$@" > "$log" 2>&1 &
  LAST_PID=$!
  pids+=("$LAST_PID")
}
link_down() { ip -n "$TAG-br" link set "b$TAG$(host_index "$1")" down; }
link_up() { ip -n "$TAG-br" link set "b$TAG$(host_index "$1")" up; }

write_profile() {
  local file=$1 secdir=${2:-} peers="" h
  for h in $HOSTS; do peers="$peers<Peer address=\"$(addr "$h")\"/>"; done
  local security=""
  if [ -n "$secdir" ]; then
    # The Security element of the shipped template, with its ${TUNER_SECURE_DIR} defaulting here.
    security=$(sed -n '/<Security>/,/<\/Security>/p' "$SRC/deploy/cyclonedds-secure.xml" |
      sed "s#\${TUNER_SECURE_DIR:-/etc/tuner/secure}#$secdir#g")
  fi
  cat > "$file" <<XML
<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">
  <General><Interfaces><NetworkInterface name="eth0"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
    <Peers>$peers</Peers><LeaseDuration>2s</LeaseDuration></Discovery>
  $security
</Domain></CycloneDDS>
XML
}

wait_for() {
  local limit=$1
  shift
  local end=$((SECONDS + limit))
  until "$@"; do
    [ $SECONDS -ge $end ] && return 1
    sleep 0.2
  done
}

# The result fields that must agree bit for bit between two `tunectl ... --json` outputs: best f,
# all 72 parameters, the evaluation count and every generation's best and mean.
result_fingerprint() {
  grep -o '"best_f":[^,}]*\|"mean_f":[^,}]*\|"evaluations":[^,}]*\|"best_params":\[[^]]*\]' "$1"
}

FAILS=0
PASSES=0
check() {
  local what=$1
  shift
  if "$@"; then
    echo "ok: $what"
    PASSES=$((PASSES + 1))
  else
    echo "FAIL: $what"
    FAILS=$((FAILS + 1))
  fi
}
finish() {
  echo "$PASSES passed, $FAILS failed"
  [ "$FAILS" = 0 ]
}

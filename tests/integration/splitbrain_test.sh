#!/usr/bin/env bash
# Two coordinators on one domain, on three hosts in network namespaces: C1 (h1, the older, with
# worker w1 and store A) and C2 (h2, with w2 and store B), partitioned from each other while the
# client host h3 reaches both, then one side, then the other:
#   1. jobs J and J3 submitted where both see them are accepted by both;
#   2. J is cancelled where only C1 hears it; a job J2 is submitted where only C2 hears it;
#   3. C2 is killed and restarted on its own store while still partitioned: it takes J and J2 up
#      again (the partition's window, which no store can close);
#   4. the partition heals: C2 meets the older C1 and steps down. J, which C1 cancelled, is
#      settled in store B as "cancelled on C1" (abandoned there: its result is in store A); J3, which C1 runs, is handed over to it; J2, which C1 never had,
#      is abandoned in store B, and the client watching it is told; C2 stops.
#   5. C1 stops and C2 is started again on store B: it revives neither job.
# Routes are cut with blackhole routes in each host, so the client host keeps both sides.
# Unsecured profile: the rules do not depend on security. Needs root (exit 77 otherwise).
set -euo pipefail
BIN=${1:?usage: splitbrain_test.sh BIN_DIR SOURCE_DIR}
SRC=${2:?usage: splitbrain_test.sh BIN_DIR SOURCE_DIR}
source "$SRC/tests/integration/netns_lib.sh"
netns_require
netns_hosts h1 h2 h3

write_profile "$WORK/plain.xml"
D=$((RANDOM % 100 + 120))
P=(--domain $D --profile "$WORK/plain.xml")
sever() { run "$1" ip route add blackhole "$(addr "$2")/32"; run "$2" ip route add blackhole "$(addr "$1")/32"; }
mend() { run "$1" ip route del blackhole "$(addr "$2")/32"; run "$2" ip route del blackhole "$(addr "$1")/32"; }
tctl() { run h3 env TUNER_IDENTITY=alice "$BIN/tunectl" "${P[@]}" --timeout 20 "$@" 2> /dev/null; }
state_of() { tctl status "$1" --json 2>/dev/null | grep -o '"state":"[^"]*"' | cut -d'"' -f4 || true; }
is_state() { [ "$(state_of "$1")" = "$2" ]; }
logs() { grep -q "$2" "$WORK/$1.log"; }
alive() { kill -0 "$1" 2>/dev/null; }

# A job that runs for minutes unless cancelled.
SLOW=$WORK/slow.textproto
{ cat "$SRC/deploy/jobs/quick.textproto"; echo 'bench_sleep_ms: 20'; } | sed 's/generations: 30/generations: 5000/' > "$SLOW"

spawn h1 "$WORK/c1.log" "$BIN/coordinator" "${P[@]}" --store "$WORK/a.sqlite"
C1=$LAST_PID
spawn h1 "$WORK/w1.log" "$BIN/worker" "${P[@]}" --id w1 --threads 1
wait_for 20 logs c1 "coordinator serving" || { echo "FAIL: C1 did not start"; cat "$WORK/c1.log"; exit 1; }

sever h1 h2
spawn h2 "$WORK/c2.log" "$BIN/coordinator" "${P[@]}" --store "$WORK/b.sqlite"
C2=$LAST_PID
spawn h2 "$WORK/w2.log" "$BIN/worker" "${P[@]}" --id w2 --threads 1
check "C2 serves its side of the partition" wait_for 30 logs c2 "coordinator serving"

# 1. Both accept J and J3.
J=jsplitboth0001
J3=jsplitboth0003
for id in $J $J3; do
  out=$(run h3 "$BIN/secure_probe" "${P[@]}" --wait 5 submit "$SLOW" $id tuner.tenant.client.alice 2 2> /dev/null)
  echo "    $id: $out"
  check "both coordinators accept $id" wait_for 20 bash -c "grep -q 'job $id .*accepted' $WORK/c1.log && grep -q 'job $id .*accepted' $WORK/c2.log"
done

# 2. J cancelled on C1's side only; J2 submitted on C2's side only.
sever h3 h2
check "J runs on C1" wait_for 30 is_state $J RUNNING
tctl cancel $J > /dev/null || true
check "J is cancelled on C1's side" wait_for 30 is_state $J CANCELLED
mend h3 h2
sever h3 h1
check "J still runs on C2's side" wait_for 30 is_state $J RUNNING
J2=$(tctl submit "$SLOW")
check "J2 runs on C2's side" wait_for 30 is_state "$J2" RUNNING

# 3. C2 crashes and comes back on its own store, still partitioned: it resumes both.
kill -KILL $C2
spawn h2 "$WORK/c2b.log" "$BIN/coordinator" "${P[@]}" --store "$WORK/b.sqlite"
C2=$LAST_PID
check "the restarted C2 resumes J and J2 while partitioned" \
  wait_for 40 bash -c "grep -q 'job $J resumed' $WORK/c2b.log && grep -q 'job $J2 resumed' $WORK/c2b.log && grep -q 'job $J3 resumed' $WORK/c2b.log"
spawn h3 "$WORK/watch.out" env TUNER_IDENTITY=alice "$BIN/tunectl" "${P[@]}" --timeout 20 watch "$J2"
WATCH=$LAST_PID
# Its progress lines say it follows J2 on C2 before the partition heals.
check "a client watches J2 on C2" wait_for 30 grep -q "gen " "$WORK/watch.out"

# 4. The partition heals: C2 steps down and settles both jobs in store B.
mend h1 h2
mend h3 h1
check "C2 meets C1 and stops" wait_for 90 bash -c "! kill -0 $C2 2>/dev/null"
check "C2 takes C1's cancel of J into its store" logs c2b "job $J: cancelled on coordinator .*; its result is there"
check "C2 abandons J2, which C1 never had" logs c2b "job $J2: abandoned: coordinator"
check "C2 hands J3 over to C1, which runs it" logs c2b "job $J3: handed over to coordinator"
check "C1 still runs J3" is_state $J3 RUNNING
check "the client watching J2 is told it was abandoned" wait_for 30 bash -c "! kill -0 $WATCH 2>/dev/null && grep -q abandoned $WORK/watch.out"
check "C1 still says J is cancelled" is_state $J CANCELLED
check "C1 never held J2" bash -c "! grep -q '$J2' $WORK/c1.log"

# 5. With C1 gone, store B revives neither job.
kill -TERM $C1
wait_for 20 bash -c "! kill -0 $C1 2>/dev/null" || true
spawn h2 "$WORK/c2c.log" "$BIN/coordinator" "${P[@]}" --store "$WORK/b.sqlite"
check "C2 serves again on store B" wait_for 30 logs c2c "coordinator serving"
message_of() { tctl status "$1" --json 2>/dev/null | grep -o '"message":"[^"]*"' | cut -d'"' -f4 || true; }
check "store B keeps J abandoned (its result is in store A)" wait_for 30 is_state $J ABANDONED
msg=$(message_of $J)
check "J's message there names the cancel on C1 ($msg)" grep -q "cancelled on coordinator" <<< "$msg"
check "store B keeps J2 abandoned" is_state "$J2" ABANDONED
check "store B keeps J3 handed over" is_state "$J3" ABANDONED
check "C2 resumed neither" bash -c "! grep -q resumed $WORK/c2c.log"
if ! finish; then
  for f in c1 c2 c2b c2c; do echo "--- $f"; tail -15 "$WORK/$f.log"; done
  cat "$WORK/watch.out"
  exit 1
fi

#!/usr/bin/env bash
# Network faults on four hosts in network namespaces, with DDS Security on: a coordinator (h1),
# workers w1 (h2) and w2 (h3), and a client host (h4).
#   1. Worker w1's link is down for 10 s mid-job, and at the same time the client host that is
#      watching the job loses the coordinator: the watcher is told within a few seconds (the 2-s
#      lease), resumes when the link is back, and the job completes with the result of an
#      undisturbed run, bit for bit.
#   2. The coordinator is cut off from every worker for 10 s: the job waits and its status says
#      so, then it resumes and completes with the undisturbed result.
# The undisturbed results are the same jobs run on h4's own loopback without faults.
# Needs root (exit 77 otherwise).
set -euo pipefail
BIN=${1:?usage: netfault_test.sh BIN_DIR SOURCE_DIR}
SRC=${2:?usage: netfault_test.sh BIN_DIR SOURCE_DIR}
source "$SRC/tests/integration/netns_lib.sh"
netns_require
netns_hosts h1 h2 h3 h4

SEC=$WORK/secure
bash "$SRC/deploy/secure/make-credentials.sh" all "$SEC" --workers "w1 w2" --clients c1 > /dev/null
write_profile "$WORK/secure.xml" "$SEC"
D=$((RANDOM % 100 + 120))
P=(--domain $D --profile "$WORK/secure.xml")
tunectl() { local h=$1; shift; run "$h" env TUNER_IDENTITY=c1 "$BIN/tunectl" "${P[@]}" "$@"; }

spawn h1 "$WORK/coordinator.log" env TUNER_IDENTITY=coordinator "$BIN/coordinator" "${P[@]}" --store "$WORK/jobs.sqlite"
spawn h2 "$WORK/w1.log" env TUNER_IDENTITY=w1 "$BIN/worker" "${P[@]}" --id w1 --threads 1
spawn h3 "$WORK/w2.log" env TUNER_IDENTITY=w2 "$BIN/worker" "${P[@]}" --id w2 --threads 1

job() {  # NAME GENERATIONS SEED
  cat > "$WORK/$1.textproto" <<EOF
name: "$1"
scenario { trajectory { preset: "helical" } t_final_s: 30 }
optimizer { algorithm: "dgwoa" population: 20 generations: $2 seed: $3 }
EOF
}
job link 80 3
job cut 40 4
generation() {  # a query that times out is asked again
  local g="" tries=0
  while [ -z "$g" ] && [ $tries -lt 3 ]; do
    g=$(tunectl h4 status "$1" --json 2>/dev/null | grep -o '"generation":[0-9]*' | cut -d: -f2 || true)
    tries=$((tries + 1))
    [ -n "$g" ] || sleep 1
  done
  echo "$g"
}
hold_cut() { local left=$(($1 - (SECONDS - cut_at))); if [ "$left" -gt 0 ]; then sleep "$left"; fi; }  # until $1 s after the cut
past_generation() { local g; g=$(generation "$1"); [ -n "$g" ] && [ "$g" -ge "$2" ]; }
log_count() { grep -c "$2" "$1" || true; }

two_workers() { [ "$(tunectl h4 workers 2>/dev/null | tail -n +2 | wc -l)" = 2 ]; }
wait_for 60 two_workers || { echo "FAIL: the workers were not discovered"; cat "$WORK"/*.log; exit 1; }

# ---- 1. a worker's link down, and the watching client's, for 10 s ----------------------------
ID1=$(tunectl h4 --timeout 30 submit "$WORK/link.textproto")
# Under load the secured handshake can take longer than the default 10 s to answer.
spawn h4 "$WORK/watch.err" env TUNER_IDENTITY=c1 "$BIN/tunectl" "${P[@]}" --timeout 30 watch "$ID1"
WATCH=$LAST_PID
wait_for 60 past_generation "$ID1" 3 || { echo "FAIL: job $ID1 did not start"; exit 1; }
joined_before=$(log_count "$WORK/coordinator.log" "worker w1 joined")
link_down h2
link_down h4
cut_at=$SECONDS
cut_ns=$(date +%s%N)
told() { grep -q "coordinator lost" "$WORK/watch.err"; }
if wait_for 10 told; then
  told_ms=$((($(date +%s%N) - cut_ns) / 1000000))
  check "the watching client is told the coordinator is lost (after ${told_ms} ms)" true
else
  check "the watching client is told the coordinator is lost within 10 s" false
fi
hold_cut 10
link_up h2
link_up h4
check "the coordinator noticed w1's loss" grep -q "worker w1 left (lost, lease expired)" "$WORK/coordinator.log"
rejoined() { [ "$(log_count "$WORK/coordinator.log" "worker w1 joined")" -gt "$joined_before" ]; }
check "w1 rejoins after its link is back" wait_for 30 rejoined
watch_ended() { local st; st=$(ps -o stat= -p "$WATCH" 2>/dev/null || true); [ -z "$st" ] || [[ $st == Z* ]]; }
check "the watch resumes and ends when the job does" wait_for 120 watch_ended
watch_rc=0
wait "$WATCH" || watch_rc=$?
check "the watch reports the job done (exit $watch_rc)" test "$watch_rc" = 0
tunectl h4 result "$ID1" --json > "$WORK/link.json"

# ---- 2. the coordinator cut off from every worker for 10 s ------------------------------------
ID2=$(tunectl h4 --timeout 30 submit "$WORK/cut.textproto")
wait_for 60 past_generation "$ID2" 3 || { echo "FAIL: job $ID2 did not start"; exit 1; }
link_down h2
link_down h3
cut_at=$SECONDS
waiting() { tunectl h4 status "$ID2" 2>/dev/null | grep -q "waiting for workers"; }
# Each status query is a new secured participant (a handshake of its own), so under load the
# queries, not the coordinator, can take seconds: the cut lasts 10 s, or longer while they run.
check "the job says it is waiting for workers" wait_for 30 waiting
g_cut=$(generation "$ID2")
hold_cut 10
sleep 2
g_end=$(generation "$ID2")
check "no generation completed while cut off (generation $g_cut, then $g_end)" test -n "$g_cut" -a "$g_cut" = "$g_end"
link_up h2
link_up h3
ended() { tunectl h4 status "$ID2" 2>/dev/null | grep -q " done "; }
check "the job resumes and completes" wait_for 120 ended
tunectl h4 result "$ID2" --json > "$WORK/cut.json"

# ---- the same jobs undisturbed ------------------------------------------------------------------
for j in link cut; do
  run h4 timeout 180 "$BIN/tunectl" --domain $D run "$WORK/$j.textproto" --workers 2 --quiet --json \
    --logs "$WORK/ref-$j" > "$WORK/ref-$j.json" 2> /dev/null
  result_fingerprint "$WORK/$j.json" > "$WORK/$j.fp"
  result_fingerprint "$WORK/ref-$j.json" > "$WORK/ref-$j.fp"
  check "job '$j' equals its undisturbed run bit for bit ($(grep -m1 best_f "$WORK/$j.fp"))" \
    cmp -s "$WORK/$j.fp" "$WORK/ref-$j.fp"
done
if ! finish; then
  tail -30 "$WORK/coordinator.log"
  tr '\r' '\n' < "$WORK/watch.err" | tail -5
  exit 1
fi

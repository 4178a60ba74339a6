#!/usr/bin/env bash
# DDS Security per role, on four hosts in network namespaces: a coordinator (h1), workers w1 (h2)
# and w2 (h3), and a host for clients and probes (h4), with credentials made by
# deploy/secure/make-credentials.sh. Checks that a secured job completes with the unsecured
# result bit for bit; that a participant without credentials discovers nothing; that a client
# certificate cannot act as a worker or publish results; that a worker certificate cannot
# submit or cancel jobs nor answer another worker's requests, even with permissions it rewrote and
# signed itself; that a monitor only reads; that a client sees, cancels and reads only its own jobs
# while an admin cancels any; and that a certificate from another CA, an expired, a revoked and a
# rotated-out one are refused. Needs root (exit 77 otherwise).
set -euo pipefail
BIN=${1:?usage: secure_test.sh BIN_DIR SOURCE_DIR}
SRC=${2:?usage: secure_test.sh BIN_DIR SOURCE_DIR}
source "$SRC/tests/integration/netns_lib.sh"
netns_require
netns_hosts h1 h2 h3 h4

SEC=$WORK/secure
MK="$SRC/deploy/secure/make-credentials.sh"
bash "$MK" all "$SEC" --workers "w1 w2" --clients "c1 c2 c3" --admins a1 --monitors m1 > /dev/null
# tunectl finds its role (client, admin, monitor) next to its credentials.
export TUNER_SECURE_DIR=$SEC
bash "$MK" add "$SEC" client old --expired > /dev/null
# What a host that missed the revocations still holds: c2 revoked, c1 rotated (re-issued).
cp -r "$SEC" "$WORK/before"
bash "$MK" revoke "$SEC" c2 > /dev/null
bash "$MK" add "$SEC" client c1 > /dev/null
bash "$SRC/deploy/secure/make-credentials.sh" all "$WORK/rogue-ca" --clients c1 > /dev/null
write_profile "$WORK/secure.xml" "$SEC"
write_profile "$WORK/rogue.xml" "$WORK/rogue-ca"
write_profile "$WORK/plain.xml"
D=$((RANDOM % 100 + 120))
P=(--domain $D --profile "$WORK/secure.xml")
as() { local who=$1; shift; env TUNER_IDENTITY="$who" "$@"; }

spawn h1 "$WORK/coordinator.log" env TUNER_IDENTITY=coordinator "$BIN/coordinator" "${P[@]}" --store "$WORK/jobs.sqlite"
spawn h2 "$WORK/w1.log" env TUNER_IDENTITY=w1 "$BIN/worker" "${P[@]}" --id w1 --threads 1
spawn h3 "$WORK/w2.log" env TUNER_IDENTITY=w2 "$BIN/worker" "${P[@]}" --id w2 --threads 1

JOB="$SRC/deploy/jobs/quick.textproto"
# 1. A secured job, and the same job without security.
if ! run h4 env TUNER_IDENTITY=c1 timeout 120 "$BIN/tunectl" "${P[@]}" --timeout 30 submit --wait --quiet --json "$JOB" \
  > "$WORK/secure.json" 2> "$WORK/secure.err"; then
  echo "FAIL: the secured job did not complete"
  cat "$WORK/secure.err" "$WORK/coordinator.log" "$WORK/w1.log" "$WORK/w2.log"
  exit 1
fi
# (h4's loopback is its own, so the built-in loopback profile meets no other test there.)
run h4 timeout 120 "$BIN/tunectl" --domain $D run "$JOB" --workers 2 --quiet --json --logs "$WORK/plain-run" > "$WORK/plain.json" 2> /dev/null
result_fingerprint "$WORK/secure.json" > "$WORK/secure.fp"
result_fingerprint "$WORK/plain.json" > "$WORK/plain.fp"
check "secured job equals the unsecured one bit for bit ($(grep -m1 best_f "$WORK/secure.fp"))" \
  cmp -s "$WORK/secure.fp" "$WORK/plain.fp"
JOB_ID=$(grep -o '"job_id":"[^"]*"' "$WORK/secure.json" | head -1 | cut -d'"' -f4)
workers=$(run h4 env TUNER_IDENTITY=m1 "$BIN/tunectl" "${P[@]}" workers)
evaluated() { echo "$workers" | awk -v w="$1" '$1 == w {print $6}'; }
check "both workers evaluated under security" test "$(evaluated w1)" -gt 0 -a "$(evaluated w2)" -gt 0

# 2. Monitor: reads everything a client reads, writes nothing.
check "monitor lists the job" bash -c "ip netns exec $TAG-h4 env TUNER_IDENTITY=m1 $BIN/tunectl ${P[*]} list | grep -q $JOB_ID"
check "monitor cannot submit" bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=m1 $BIN/tunectl ${P[*]} submit $JOB 2>&1 | grep -q '^j'"
probe() { run h4 env TUNER_IDENTITY="$1" "$BIN/secure_probe" "${P[@]}" --wait 3 "${@:2}"; }
refused() { local out; out=$(probe "$@" 2>/dev/null || true); echo "    $1 ${*:2}: $out"; [[ $out == refused:* ]]; }
check "monitor cannot cancel" refused m1 write tuner_job_control -

# 3. No credentials: discovery finds no writer at all, and no coordinator answers.
out=$(run h4 "$BIN/secure_probe" --domain $D --profile "$WORK/plain.xml" discover 4)
echo "    without credentials: $out"
check "a participant without credentials discovers no writer" test "$(echo "$out" | awk '{print $4}')" = 0
check "a participant without credentials finds no coordinator" \
  bash -c "! ip netns exec $TAG-h4 $BIN/tunectl --domain $D --profile $WORK/plain.xml --timeout 4 list"

# 4. A client certificate cannot act as a worker or publish results.
check "client cannot announce a worker" refused c1 write tuner_worker_info tuner.worker.c1
check "client cannot write evaluation results" refused c1 write tuner_eval_result tuner.worker.w1
check "client cannot write job results" refused c1 write tuner_job_result -
check "client cannot write job statuses" refused c1 write tuner_job_status -
check "client cannot write a coordinator presence" refused c1 write tuner_coordinator -
check "worker cannot write a coordinator presence" refused w1 write tuner_coordinator -
check "client cannot read evaluation requests" refused c1 read tuner_eval_request tuner.worker.w1
check "a worker run with a client certificate does not start" \
  bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=c1 timeout 20 $BIN/worker ${P[*]} --id c1 --threads 1 > $WORK/c1-worker.log 2>&1"
grep -q "Not Allowed By Security" "$WORK/c1-worker.log" || { echo "    (worker log: $(tail -1 "$WORK/c1-worker.log"))"; }

# 5. A worker certificate cannot submit or cancel, nor answer (or even see) another's requests.
check "worker cannot submit jobs" refused w1 write tuner_job_submit -
check "worker cannot cancel jobs" refused w1 write tuner_job_control -
check "tunectl with a worker certificate cannot submit" \
  bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=w1 timeout 30 $BIN/tunectl ${P[*]} submit $JOB > /dev/null 2>&1"
check "tunectl with a worker certificate cannot cancel" \
  bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=w1 timeout 30 $BIN/tunectl ${P[*]} cancel $JOB_ID > /dev/null 2>&1"
check "worker cannot read another worker's requests" refused w1 read tuner_eval_request tuner.worker.w2
check "worker cannot write results in another worker's partition" refused w1 write tuner_eval_result tuner.worker.w2
check "worker cannot write in every worker's partition" refused w1 write tuner_eval_result 'tuner.worker.*'
check "worker cannot answer another worker's requests" refused w1 forge-results w2 w1 2
check "worker w1's certificate cannot run as worker w2" \
  bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=w1 timeout 20 $BIN/worker ${P[*]} --id w2 --threads 1 > /dev/null 2>&1"
out=$(probe w1 read tuner_eval_request tuner.worker.w1 2>/dev/null || true)
check "worker may read its own requests (the coordinator's writer matched: $out)" test "$out" = "created (1 writers)"
# A worker that rewrites its own permissions (every worker's partition) and signs them with a
# permissions CA of its own, trusted only locally: its local checks pass, but the others verify
# its permissions against the real permissions CA and refuse it, so it sees no request at all.
T=$WORK/tampered
mkdir -p "$T/w1"
cp "$SEC/identity_ca.pem" "$SEC/crl.pem" "$SEC/w1/cert.pem" "$SEC/w1/key.pem" "$T/" 2>/dev/null
mv "$T/cert.pem" "$T/key.pem" "$T/w1/"
cp "$WORK/rogue-ca/permissions_ca.pem" "$T/"
rogue_sign() { openssl smime -sign -in "$1" -text -out "$2" -signer "$WORK/rogue-ca/permissions_ca.pem" -inkey "$WORK/rogue-ca/private/permissions_ca.key"; }
rogue_sign "$SEC/governance.xml" "$T/governance.p7s"
sed 's/tuner\.worker\.w1/tuner.worker.*/g' "$SEC/w1/permissions.xml" > "$T/w1/permissions.xml"
rogue_sign "$T/w1/permissions.xml" "$T/w1/permissions.p7s"
write_profile "$WORK/tampered.xml" "$T"
tampered() { run h4 env TUNER_IDENTITY=w1 "$BIN/secure_probe" --domain $D --profile "$WORK/tampered.xml" --wait 4 "$@" 2>/dev/null || true; }
out=$(tampered read tuner_eval_request tuner.worker.w2)
check "self-signed wider permissions pass locally but match nothing ($out)" test "$out" = "created (0 writers)"
run h4 env TUNER_IDENTITY=c1 "$BIN/tunectl" "${P[@]}" submit "$JOB" > /dev/null
out=$(tampered forge-results w2 w1 5)
check "and answer none of w2's requests while a job runs ($out)" test "$out" = "forged 0 results"
out=$(probe w1 write tuner_eval_result tuner.worker.w1 || true)
check "worker may write results in its own partition (reached the coordinator: $out)" test "$out" = "wrote (1 readers)"

# 6. Certificates from another CA, and expired ones, are refused.
check "a certificate from another CA finds no coordinator" \
  bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=c1 $BIN/tunectl --domain $D --profile $WORK/rogue.xml --timeout 4 list > $WORK/rogue.out 2>&1"
out=$(run h4 env TUNER_IDENTITY=c1 "$BIN/secure_probe" --domain $D --profile "$WORK/rogue.xml" discover 4 2>/dev/null)
check "a certificate from another CA discovers no writer ($out)" test "$(echo "$out" | awk '{print $4}')" = 0
check "an expired certificate is refused" \
  bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=old $BIN/tunectl ${P[*]} --timeout 4 list > $WORK/expired.out 2>&1"
echo "    expired: $(tail -1 "$WORK/expired.out")"
# 7. Revoked and rotated-out certificates are refused by the others, whose CRL lists them (the
#    refused participant uses the older CRL, so only the remote side can stop it).
old_creds() { run h4 env TUNER_SECURE_DIR="$WORK/before" TUNER_IDENTITY="$1" "$BIN/tunectl" --domain $D --profile "$WORK/before.xml" --timeout 4 list > /dev/null 2>&1; }
write_profile "$WORK/before.xml" "$WORK/before"
refused_old() { ! old_creds "$1"; }
check "a revoked certificate finds no coordinator" refused_old c2
check "a rotated-out certificate finds no coordinator" refused_old c1
check "the coordinator logs the revoked certificates" grep -q "certificate revoked" "$WORK/coordinator.log"

# 8. Job ownership: the partition a client may write in names it, so c3 neither sees, reads nor
#    cancels c1's jobs, nor writes or reads in c1's partition, nor passes for an admin; admin a1
#    sees every job and cancels c1's.
SLOW=$WORK/slow.textproto
{ cat "$JOB"; echo 'bench_sleep_ms: 20'; } | sed 's/generations: 30/generations: 2000/' > "$SLOW"
SLOW_ID=$(run h4 env TUNER_IDENTITY=c1 "$BIN/tunectl" "${P[@]}" submit "$SLOW")
c3() { run h4 env TUNER_IDENTITY=c3 "$BIN/tunectl" "${P[@]}" --timeout 10 "$@"; }
check "the coordinator records c1 as the job's owner" \
  bash -c "ip netns exec $TAG-h4 env TUNER_IDENTITY=a1 $BIN/tunectl ${P[*]} status $JOB_ID --json | grep -q '\"owner\":\"client.c1\"'"
list3=$(c3 list)
check "c3 lists none of c1's jobs" bash -c "! grep -q -e $JOB_ID -e $SLOW_ID <<< '$list3'"
check "c3 cannot read c1's result" bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=c3 $BIN/tunectl ${P[*]} result $JOB_ID > /dev/null 2>&1"
check "c3 cannot cancel c1's job" bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=c3 $BIN/tunectl ${P[*]} cancel $SLOW_ID > $WORK/c3-cancel.out 2>&1"
echo "    c3 cancel: $(tail -1 "$WORK/c3-cancel.out")"
check "c3 cannot read statuses in c1's partition" refused c3 read tuner_job_status tuner.tenant.client.c1
check "c3 cannot read results in c1's partition" refused c3 read tuner_job_result tuner.tenant.client.c1
check "c3 cannot read every job's statuses" refused c3 read tuner_job_status -
check "c3 cannot write cancels in c1's partition" refused c3 write tuner_job_control tuner.tenant.client.c1
check "c3 cannot write cancels as an admin" refused c3 write tuner_job_control tuner.tenant.admin.c3
# A cancel that c3 may write (in its own partition) for c1's job reaches the coordinator, which refuses it.
out=$(probe c3 write tuner_job_control tuner.tenant.client.c3 --job "$SLOW_ID" 2>/dev/null || true)
echo "    c3's own cancel of c1's job: $out"
check "the coordinator refuses c3's cancel of c1's job" \
  wait_for 20 grep -q "client.c3 may not cancel job $SLOW_ID, which client.c1 owns: refused" "$WORK/coordinator.log"
check "tunectl --role admin with c3's certificate cannot cancel" \
  bash -c "! ip netns exec $TAG-h4 env TUNER_IDENTITY=c3 timeout 30 $BIN/tunectl ${P[*]} --role admin cancel $SLOW_ID > /dev/null 2>&1"
state() { run h4 env TUNER_IDENTITY="$1" "$BIN/tunectl" "${P[@]}" status "$SLOW_ID" --json | grep -o '"state":"[^"]*"' | cut -d'"' -f4; }
check "c1's job still runs after c3's attempts ($(state c1))" test "$(state c1)" = RUNNING
check "the admin lists c1's jobs" bash -c "ip netns exec $TAG-h4 env TUNER_IDENTITY=a1 $BIN/tunectl ${P[*]} list | grep -q $SLOW_ID"
check "the admin cancels c1's job" run h4 env TUNER_IDENTITY=a1 timeout 60 "$BIN/tunectl" "${P[@]}" --timeout 30 cancel "$SLOW_ID"
check "c1 sees its job cancelled ($(state c1))" test "$(state c1)" = CANCELLED
check "the coordinator logs the admin's cancel" grep -q "of client.c1 cancelled by admin.a1" "$WORK/coordinator.log"

# The coordinator kept its two workers and nothing else.
workers=$(run h4 env TUNER_IDENTITY=m1 "$BIN/tunectl" "${P[@]}" workers | tail -n +2 | awk '{print $1}' | sort | tr '\n' ' ')
check "the coordinator lists exactly w1 and w2 ($workers)" test "$workers" = "w1 w2 "
if ! finish; then
  tail -20 "$WORK/coordinator.log"
  exit 1
fi

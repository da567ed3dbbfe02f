#!/usr/bin/env bash
# Processes that die without cleaning up (kill -9) on domain 180, loopback
# only, with the loopback profile's shared memory:
#  1. after a client is killed during its job, the next clients are served;
#  2. a server killed with a job running and two queued, restarted on its
#     --state-dir: the finished result is still there, the three jobs end once, and
#     their waiting clients get their results without being restarted;
#  3. a server killed and not restarted: the waiting client says so within
#     the lease and gives up after --wait-for-restart (exit 1);
#  4. --failover: the job of a killed server finishes on the other, once;
#  5. a corrupt journal: a clear error naming it; --reset-state sets it aside;
#  6. --orphan-grace: the job of a killed client is cancelled once its
#     participant is lost; a detached job (its client exited cleanly) runs on.
#
# Fast DDS 2.9.1 alone fails this: the next client took the killed one's
# shared-memory port, found it a zombie and remade it, while the server kept
# writing into the removed segment (5 of 5 clients in a row: "no asered
# server answered within 10 s"). See create_with_own_shm_ports in
# common/dds/dds_support.cpp.
source "$(dirname "$0")/lib.sh"
ASERED=$1
CLIENT=$2
SRC=$3
DOMAIN=180
MODEL=$SRC/examples/hammerand3.json

python3 "$SRC/tests/service/big_model.py" "$tmp/big.json"

"$ASERED" --domain $DOMAIN --id crash-server --workers 2 2>"$tmp/server.log" &
server_pid=$!
pids+=("$server_pid")
"$CLIENT" --domain $DOMAIN reduce "$MODEL" --order 1 > /dev/null

# A client killed while the server sends it progress.
"$CLIENT" --domain $DOMAIN --client-id doomed sweep "$tmp/big.json" --points 40 >/dev/null 2>&1 &
doomed=$!
wait_for_servers '"running": [1-9]'
sleep 0.5
kill -KILL "$doomed"
wait "$doomed" 2>/dev/null || true

passed=0
for i in 1 2 3 4 5; do
  start=$(date +%s%N)
  if ! "$CLIENT" --domain $DOMAIN --timeout 5 --json reduce "$MODEL" --order 1 > "$tmp/r.json" 2>"$tmp/err"; then
    fail "client $i after the kill: $(cat "$tmp/err")"
  fi
  grep -q '"order": 1' "$tmp/r.json" || fail "client $i: no reduced model"
  echo "client $i after the kill: served in $(( ($(date +%s%N) - start) / 1000000 )) ms"
  passed=$((passed + 1))
done
kill -TERM "$server_pid"; wait "$server_pid" || true; reaped "$server_pid"

# --- 2. kill -9 and restart on the same journal -----------------------------
state=$tmp/state
"$ASERED" --domain $DOMAIN --state-dir "$state" --workers 1 2>"$tmp/s2.log" &
server_pid=$!
pids+=("$server_pid")
done_job=$("$CLIENT" --domain $DOMAIN --client-id carol --detach reduce "$MODEL" --order 2)
"$CLIENT" --domain $DOMAIN --client-id carol --json result "$done_job" > "$tmp/before.json"
"$CLIENT" --domain $DOMAIN --client-id alice --json sweep "$tmp/big.json" --points 24 > "$tmp/alice.json" 2>"$tmp/alice.err" &
alice=$!
wait_for_servers '"running": 1'
"$CLIENT" --domain $DOMAIN --client-id bob --json reduce "$MODEL" --order 1 > "$tmp/bob.json" 2>"$tmp/bob.err" &
bob=$!
wait_for_servers '"queue_depth": 1'
"$CLIENT" --domain $DOMAIN --client-id dave --json reduce "$MODEL" --order 2 > "$tmp/dave.json" 2>"$tmp/dave.err" &
dave=$!
wait_for_servers '"queue_depth": 2'
server_id=$(grep -o 'asered: [^ ]* serving' "$tmp/s2.log" | cut -d' ' -f2)
kill -KILL "$server_pid"; wait "$server_pid" 2>/dev/null || true; reaped "$server_pid"
sleep 1
"$ASERED" --domain $DOMAIN --state-dir "$state" --workers 1 2>"$tmp/s2b.log" &
server_pid=$!
pids+=("$server_pid")
wait "$alice" || fail "alice's running job after the restart: $(tr '\r' '\n' < "$tmp/alice.err" | tail -3)"
wait "$bob" || fail "bob's queued job after the restart: $(tail -3 "$tmp/bob.err")"
wait "$dave" || fail "dave's queued job after the restart: $(tail -3 "$tmp/dave.err")"
# The constructor recovers the journal (and may finish the jobs) before main
# prints the serving line: under load the clients can be done first.
for _ in $(seq 100); do grep -q "asered: .* serving" "$tmp/s2b.log" && break; sleep 0.1; done
grep -q "asered: $server_id serving" "$tmp/s2b.log" || fail "the restart took another id:" "$tmp/s2b.log"
grep -q "1 finished jobs published again, 2 queued jobs queued again, 1 interrupted jobs to run again (read in" "$tmp/s2b.log" ||
  fail "the journal was not read back as expected:" "$tmp/s2b.log"
grep -q '"recommended_alpha"' "$tmp/alice.json" || fail "alice has no sweep result"
grep -q '"order": 1' "$tmp/bob.json" || fail "bob has no reduced model"
grep -q '"order": 2' "$tmp/dave.json" || fail "dave has no reduced model"
"$CLIENT" --domain $DOMAIN --client-id carol --json result "$done_job" > "$tmp/after.json"
python3 - "$tmp/before.json" "$tmp/after.json" <<'PY' || fail "the finished result changed across the restart"
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:])
assert a == b, "differs"
PY
"$CLIENT" --domain $DOMAIN jobs --all > "$tmp/jobs.txt"
for who in alice bob carol dave; do
  [ "$(grep -c " $who " "$tmp/jobs.txt")" = 1 ] && grep " $who " "$tmp/jobs.txt" | grep -q succeeded ||
    fail "$who's job is not listed once, succeeded:" "$tmp/jobs.txt"
done
echo "restart: the finished result read back unchanged; the running and the two queued jobs ended once each"
passed=$((passed + 1))

# --- 3. killed, not restarted: the waiting client says so and gives up -------
"$CLIENT" --domain $DOMAIN --client-id erin --wait-for-restart 2 sweep "$tmp/big.json" --points 40 > /dev/null 2>"$tmp/erin.err" &
erin=$!
wait_for_servers '"running": 1'
kill -KILL "$server_pid"; wait "$server_pid" 2>/dev/null || true; reaped "$server_pid"
set +e
wait "$erin"; erin_rc=$?
set -e
[ $erin_rc = 1 ] || fail "a client whose server died exited $erin_rc"
grep -q "asered $server_id is gone; job .* was running at" "$tmp/erin.err" &&
  grep -q "did not come back within 2 s" "$tmp/erin.err" ||
  fail "the client did not say its server was gone: $(tr '\r' '\n' < "$tmp/erin.err" | tail -3)"
echo "server gone: the client said so and gave up after --wait-for-restart"
passed=$((passed + 1))

# --- 4. --failover to the other server ---------------------------------------
"$ASERED" --domain $DOMAIN --id srvA --state-dir "$tmp/a" --workers 1 2>"$tmp/a.log" &
server_pid=$!
pids+=("$server_pid")
"$ASERED" --domain $DOMAIN --id srvB --state-dir "$tmp/b" --workers 1 2>"$tmp/b.log" &
other_pid=$!
pids+=("$other_pid")
"$CLIENT" --domain $DOMAIN --client-id frank --server srvA --failover --json sweep "$tmp/big.json" --points 24 \
  > "$tmp/frank.json" 2>"$tmp/frank.err" &
frank=$!
wait_for_servers '"running": 1'
kill -KILL "$server_pid"; wait "$server_pid" 2>/dev/null || true; reaped "$server_pid"
wait "$frank" || fail "the failed-over job: $(tr '\r' '\n' < "$tmp/frank.err" | tail -3)"
grep -q '"server": "srvB"' "$tmp/frank.json" || fail "the job did not finish on srvB"
grep -q "submitted again to asered srvB" "$tmp/frank.err" || fail "no failover notice"
"$CLIENT" --domain $DOMAIN jobs --all > "$tmp/jobs.txt"
[ "$(grep -c " frank " "$tmp/jobs.txt")" = 1 ] || fail "frank's job listed twice:" "$tmp/jobs.txt"
echo "failover: the job finished on srvB, once"
passed=$((passed + 1))
kill -TERM "$other_pid"; wait "$other_pid" || true; reaped "$other_pid"

# --- 5. a corrupt journal ----------------------------------------------------
head -c 4096 /dev/urandom > "$tmp/a/asered.db"
rm -f "$tmp/a/asered.db-wal" "$tmp/a/asered.db-shm"
set +e
"$ASERED" --domain $DOMAIN --id srvA --state-dir "$tmp/a" 2>"$tmp/corrupt.err"; corrupt_rc=$?
set -e
[ $corrupt_rc = 1 ] && grep -q "the job journal $tmp/a/asered.db is unreadable" "$tmp/corrupt.err" &&
  grep -q -- "--reset-state" "$tmp/corrupt.err" ||
  fail "a corrupt journal (exit $corrupt_rc): $(cat "$tmp/corrupt.err")"
"$ASERED" --domain $DOMAIN --id srvA --state-dir "$tmp/a" --reset-state 2>"$tmp/reset.log" &
server_pid=$!
pids+=("$server_pid")
"$CLIENT" --domain $DOMAIN --json reduce "$MODEL" --order 1 > "$tmp/r.json"
grep -q "the previous journal was moved to $tmp/a/asered.db.reset-" "$tmp/reset.log" ||
  fail "--reset-state did not say what it did:" "$tmp/reset.log"
ls "$tmp/a"/asered.db.reset-* > /dev/null || fail "the corrupt journal was not kept aside"
echo "corrupt journal: refused with its path; --reset-state set it aside"
passed=$((passed + 1))

kill -TERM "$server_pid"; wait "$server_pid" || true; reaped "$server_pid"

# --- 6. orphans ------------------------------------------------------------------
"$ASERED" --domain $DOMAIN --id orphan-srv --workers 2 --orphan-grace 1 2>"$tmp/o.log" &
server_pid=$!
pids+=("$server_pid")
kept=$("$CLIENT" --domain $DOMAIN --client-id gina --detach sweep "$tmp/big.json" --points 400)
"$CLIENT" --domain $DOMAIN --client-id hank sweep "$tmp/big.json" --points 400 > /dev/null 2>&1 &
hank=$!
wait_for_servers '"running": 2'
kill -KILL "$hank"; wait "$hank" 2>/dev/null || true
# A client's lease is 8 s (client.cpp), then 1 s of grace.
for _ in $(seq 60); do
  "$CLIENT" --domain $DOMAIN --client-id observer jobs --all > "$tmp/jobs.txt"
  grep " hank " "$tmp/jobs.txt" | grep -q cancelled && break
  sleep 0.5
done
grep " hank " "$tmp/jobs.txt" | grep -q "cancelled.*its client hank was lost" ||
  fail "the killed client's job was not cancelled as an orphan:" "$tmp/jobs.txt"
grep "^$kept " "$tmp/jobs.txt" | grep -q "running" ||
  fail "the detached job did not run on:" "$tmp/jobs.txt"
echo "orphans: the killed client's job was cancelled, the detached one ran on"
passed=$((passed + 1))

echo "crash_processes: $passed passed, 0 failed"

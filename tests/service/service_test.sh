#!/usr/bin/env bash
# asered and ase-client as separate processes on domain 171 (loopback only):
# a reduction through the server equals the --embedded one bit for bit; a
# client with no server answering fails clearly; SIGTERM ends asered with
# exit 0 after publishing the final status of a running job.
# With a fourth argument "secure" the same runs on domain 172 with DDS
# Security: a team keystore in a temporary folder, the server and every
# analyst with their own enclave (deploy/security/keystore.sh), and an
# observer for the list of every analyst's jobs.
source "$(dirname "$0")/lib.sh"
ASERED=$1
CLIENT=$2
SRC=$3
MODE=${4:-open}
DOMAIN=171
MODEL=$SRC/examples/hammerand3.json

SERVER_SECURITY=()
if [ "$MODE" = secure ]; then
  DOMAIN=172
  ks=$tmp/keystore
  "$SRC/deploy/security/keystore.sh" init "$ks" >/dev/null
  "$SRC/deploy/security/keystore.sh" add "$ks" proc-server --role server >/dev/null
  for who in analyst carol dave doomed; do "$SRC/deploy/security/keystore.sh" add "$ks" $who >/dev/null; done
  "$SRC/deploy/security/keystore.sh" add "$ks" auditor --role observer >/dev/null
  SERVER_SECURITY=(--security "$ks/proc-server")
fi
# as NAME ARGS...: ase-client as the analyst NAME (its client id, or with
# security its enclave, whose name is the client id).
as() {
  local who=$1
  shift
  if [ "$MODE" = secure ]; then "$CLIENT" --security "$ks/$who" "$@"; else "$CLIENT" --client-id "$who" "$@"; fi
}

# No server: a clear message and a non-zero exit within --timeout.
if as analyst --domain $DOMAIN --timeout 1 reduce "$MODEL" --order 2 2>"$tmp/err"; then
  fail "reduce without a server succeeded"
fi
grep -q "no asered server" "$tmp/err" || fail "unclear message: $(cat "$tmp/err")"

"$ASERED" --domain $DOMAIN --id proc-server --workers 2 "${SERVER_SECURITY[@]}" 2>"$tmp/server.log" &
server_pid=$!
pids+=("$server_pid")

as analyst --domain $DOMAIN --json reduce "$MODEL" --order 2 --alpha 1000 > "$tmp/remote.json"
"$CLIENT" --embedded --json reduce "$MODEL" --order 2 --alpha 1000 > "$tmp/embedded.json"
# Identical documents except the server's name, the job id and the timings;
# both name the same model content hash.
strip='import json,sys; d=json.load(open(sys.argv[1])); [d.pop(k,None) for k in ("server","server_info","job_id","timings")]; print(json.dumps(d,indent=1,sort_keys=True))'
python3 -c "$strip" "$tmp/remote.json" > "$tmp/a"
python3 -c "$strip" "$tmp/embedded.json" > "$tmp/b"
grep -q '"timings"' "$tmp/remote.json" || fail "the result has no timings"
grep -q '"model_hash": "[0-9a-f]\{16\}"' "$tmp/remote.json" || fail "no model_hash in the result"
grep -q '"job_id": "[0-9a-f-]\{36\}"' "$tmp/remote.json" || fail "the result does not name its (UUID) job id"
cmp -s "$tmp/a" "$tmp/b" || { echo "FAIL: remote and embedded results differ"; diff "$tmp/a" "$tmp/b" | head; exit 1; }
grep -q '"server": "proc-server"' "$tmp/remote.json" || fail "not run on proc-server"

# Publish a model once and refer to it by id.
as analyst --domain $DOMAIN servers > "$tmp/servers.txt" || true
grep -q proc-server "$tmp/servers.txt" || fail "server not listed: $(cat "$tmp/servers.txt")" "$tmp/server.log"

# --detach returns the job id once the server holds the job; `result` fetches
# it; `jobs` lists this client's jobs (kind, model, state), `jobs --all`
# every client's, and another client's plain `jobs` does not show them.
job=$(as carol --domain $DOMAIN --detach reduce "$MODEL" --order 2)
[[ "$job" =~ ^[0-9a-f-]{36}$ ]] || fail "--detach printed '$job', not a job id"
as carol --domain $DOMAIN --json result "$job" > "$tmp/detached.json"
grep -q '"order": 2' "$tmp/detached.json" || fail "the detached job's result: $(head -c 300 "$tmp/detached.json")"
as dave --domain $DOMAIN reduce "$MODEL" --order 1 > /dev/null
as carol --domain $DOMAIN jobs > "$tmp/jobs.txt"
grep -q "^$job reduce .*succeeded 100%.* proc-server .*hammerand3" "$tmp/jobs.txt" ||
  fail "jobs does not list $job:" "$tmp/jobs.txt"
[ "$(grep -c ' reduce ' "$tmp/jobs.txt")" = 1 ] || fail "carol's jobs list others':" "$tmp/jobs.txt"
# With security only an observer may list every analyst's jobs.
if [ "$MODE" = secure ]; then as auditor --domain $DOMAIN jobs --all > "$tmp/all.txt"
else as carol --domain $DOMAIN jobs --all > "$tmp/all.txt"; fi
grep -q " dave " "$tmp/all.txt" && grep -q " carol " "$tmp/all.txt" ||
  fail "jobs --all lacks a client:" "$tmp/all.txt"
as carol --domain $DOMAIN jobs --watch --count 2 --interval 0.2 > "$tmp/watch.txt"
[ "$(grep -c '^# [0-9][0-9]:' "$tmp/watch.txt")" = 2 ] || fail "jobs --watch (not a terminal):" "$tmp/watch.txt"

# A long job is running when SIGTERM arrives: the client sees a terminal state.
# (The model is also used first for a client killed mid-job.)
python3 "$SRC/tests/service/big_model.py" "$tmp/big.json"
# A client killed mid-job: the server finishes (or drops) it and keeps serving.
as doomed --domain $DOMAIN sweep "$tmp/big.json" --points 40 >/dev/null 2>&1 &
doomed=$!
sleep 2
kill -KILL "$doomed" 2>/dev/null || true
wait "$doomed" 2>/dev/null || true
# The killed client's shared-memory ports are left locked (a zombie); with
# Fast DDS's own choice of ports the next clients took them over and the
# server's messages went into the removed segment: 5 of 5 clients in a row got
# no answer (dds_support.cpp, create_with_own_shm_ports). Three in a row now.
for i in 1 2 3; do
  as analyst --domain $DOMAIN --timeout 5 --json reduce "$MODEL" --order 1 > "$tmp/after_kill.json" ||
    fail "client $i after a client was killed got no answer" "$tmp/server.log"
  grep -q '"order": 1' "$tmp/after_kill.json" || fail "server stopped serving after a client was killed"
done

# SIGTERM once this job runs, not after a fixed sleep: the killed client's
# job may still be running, and a loaded machine may take seconds to start a
# client, so wait for an idle server first, then for the new job.
running() { as analyst --domain $DOMAIN --json --timeout 2 servers 2>/dev/null | grep -o '"running": [0-9]*' | grep -o '[0-9]*$'; }
for _ in $(seq 240); do [ "$(running)" = 0 ] && break; sleep 0.25; done
set +e
as analyst --domain $DOMAIN sweep "$tmp/big.json" --points 400 2>"$tmp/long.err" >/dev/null &
client_pid=$!
for _ in $(seq 240); do r=$(running); [ -n "$r" ] && [ "$r" -ge 1 ] && break; sleep 0.25; done
sleep 0.5
kill -TERM "$server_pid"
wait "$server_pid"; server_rc=$?
reaped "$server_pid"
wait "$client_pid"; client_rc=$?
set -e
[ $server_rc -eq 0 ] || fail "asered exited $server_rc" "$tmp/server.log"
[ $client_rc -ne 0 ] || fail "the interrupted job reported success"
grep -q -E "cancelled.*shutting down|shutting down" "$tmp/long.err" || fail "client saw: $(cat "$tmp/long.err")"
grep -q "stopping" "$tmp/server.log" || fail "no clean stop in the log"
echo "service_processes ($MODE): 1 passed, 0 failed"

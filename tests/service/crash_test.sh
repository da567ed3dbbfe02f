#!/usr/bin/env bash
# Processes that die without cleaning up (kill -9) on domain 180, loopback
# only, with the loopback profile's shared memory: after a client is killed
# during its job, the next clients on the host are all served.
#
# Fast DDS 2.9.1 alone fails this: the next client took the killed one's
# shared-memory port, found it a zombie and remade it, while the server kept
# writing into the removed segment (5 of 5 clients in a row: "no asered
# server answered within 10 s"). See create_with_own_shm_ports in
# common/dds/dds_support.cpp.
set -euo pipefail
ASERED=$1
CLIENT=$2
SRC=$3
DOMAIN=180
MODEL=$SRC/examples/hammerand3.json
tmp=$(mktemp -d)
server_pid=""
cleanup() { [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null || true; rm -rf "$tmp"; }
trap cleanup EXIT

python3 - "$tmp/big.json" <<'PY'
import json, random, sys
random.seed(4)
n = 220
A = [[(-1.0 - i * 0.05 if i == j else random.gauss(0, 0.01)) for j in range(n)] for i in range(n)]
B = [[random.gauss(0, 1)] for _ in range(n)]
C = [[random.gauss(0, 1) for _ in range(n)]]
json.dump({"format": "ase-model/1", "name": "big", "state_space": {"A": A, "B": B, "C": C}}, open(sys.argv[1], "w"))
PY

"$ASERED" --domain $DOMAIN --id crash-server --workers 2 2>"$tmp/server.log" &
server_pid=$!
"$CLIENT" --domain $DOMAIN reduce "$MODEL" --order 1 > /dev/null

# A client killed while the server sends it progress.
"$CLIENT" --domain $DOMAIN --client-id doomed sweep "$tmp/big.json" --points 40 >/dev/null 2>&1 &
doomed=$!
for _ in $(seq 80); do
  "$CLIENT" --domain $DOMAIN --json --timeout 2 servers 2>/dev/null | grep -q '"running": [1-9]' && break
  sleep 0.25
done
sleep 0.5
kill -KILL "$doomed"
wait "$doomed" 2>/dev/null || true

passed=0
for i in 1 2 3 4 5; do
  start=$(date +%s%N)
  if ! "$CLIENT" --domain $DOMAIN --timeout 5 --json reduce "$MODEL" --order 1 > "$tmp/r.json" 2>"$tmp/err"; then
    echo "FAIL: client $i after the kill: $(cat "$tmp/err")"; exit 1
  fi
  grep -q '"order": 1' "$tmp/r.json" || { echo "FAIL: client $i: no reduced model"; exit 1; }
  echo "client $i after the kill: served in $(( ($(date +%s%N) - start) / 1000000 )) ms"
  passed=$((passed + 1))
done
echo "crash_processes: $passed passed, 0 failed"

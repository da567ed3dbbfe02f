#!/usr/bin/env bash
# Discovery through a Fast DDS Discovery Server on loopback, no multicast:
# fast-discovery-server, three asered and two analysts' clients, all CLIENTs
# of it (tests/service/fastdds-ds-client.xml, the deployed
# deploy/fastdds-discovery-server.xml with 127.0.0.1). 20 jobs: every one
# ends once, SUCCEEDED, and they spread over the servers.
set -euo pipefail
ASERED=$1
CLIENT=$2
SRC=$3
DOMAIN=181
PORT=11881
MODEL=$SRC/examples/hammerand3.json
tmp=$(mktemp -d)
pids=()
cleanup() {
  [ "$BASHPID" = "$$" ] || return 0  # a forked child that bash sends here must not clean up (see restart_stress.py)
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
sed "s/PORT_PLACEHOLDER/$PORT/" "$SRC/tests/service/fastdds-ds-node.xml" > "$tmp/node.xml"
sed "s/PORT_PLACEHOLDER/$PORT/" "$SRC/tests/service/fastdds-ds-client.xml" > "$tmp/client.xml"
# The deployed template differs from the test's client profile only where it must.
grep -q "<discoveryProtocol>CLIENT</discoveryProtocol>" "$SRC/deploy/fastdds-discovery-server.xml" ||
  { echo "FAIL: the deployed profile is not a discovery client"; exit 1; }
unset FASTRTPS_DEFAULT_PROFILES_FILE
fast-discovery-server -x "$tmp/node.xml" > "$tmp/ds.log" 2>&1 &
pids+=($!)
for k in 1 2 3; do
  "$ASERED" --domain $DOMAIN --profile "$tmp/client.xml" --id ds-srv$k --workers 1 2>"$tmp/s$k.log" &
  pids+=($!)
done
# Until all three are up and announced (they start in parallel with this
# client; on a loaded machine one may take seconds), at most 30 s.
for _ in $(seq 30); do
  "$CLIENT" --domain $DOMAIN --profile "$tmp/client.xml" --timeout 10 servers > "$tmp/servers.txt" 2>&1 || true
  [ "$(grep -c '^ds-srv[123] ' "$tmp/servers.txt")" = 3 ] && break
  sleep 0.5
done
for k in 1 2 3; do
  grep -q "ds-srv$k" "$tmp/servers.txt" || { echo "FAIL: ds-srv$k not discovered:"; cat "$tmp/servers.txt" "$tmp/ds.log"; exit 1; }
done
jobs=()
for who in ana ben; do
  for i in $(seq 10); do
    jobs+=("$("$CLIENT" --domain $DOMAIN --profile "$tmp/client.xml" --client-id $who --detach reduce "$MODEL" --order 2)")
  done
done
[ ${#jobs[@]} = 20 ] || { echo "FAIL: ${#jobs[@]} jobs submitted"; exit 1; }
# Every job ends (3-state reductions: within a second or two).
for _ in $(seq 40); do
  "$CLIENT" --domain $DOMAIN --profile "$tmp/client.xml" --client-id ana jobs --all > "$tmp/all.txt"
  [ "$(grep -c ' succeeded ' "$tmp/all.txt")" -ge 20 ] && break
  sleep 0.25
done
for j in "${jobs[@]}"; do
  [ "$(grep -c "^$j " "$tmp/all.txt")" = 1 ] || { echo "FAIL: job $j not listed once:"; cat "$tmp/all.txt"; exit 1; }
  grep "^$j " "$tmp/all.txt" | grep -q succeeded || { echo "FAIL: job $j did not succeed:"; cat "$tmp/all.txt"; exit 1; }
done
used=$(grep -o "ds-srv[123]" "$tmp/all.txt" | sort | uniq -c | tr -s ' ' | tr '\n' ';')
[ "$(grep -o "ds-srv[123]" "$tmp/all.txt" | sort -u | wc -l)" -ge 2 ] ||
  { echo "FAIL: all 20 jobs on one server: $used"; exit 1; }
# None ran twice: the servers' own counts add up to 20.
done_total=$("$CLIENT" --domain $DOMAIN --profile "$tmp/client.xml" --json servers |
  python3 -c 'import json,sys; print(sum(s["jobs_done"] for s in json.load(sys.stdin)["servers"]))')
[ "$done_total" = 20 ] || { echo "FAIL: the servers ran $done_total jobs, not 20"; exit 1; }
echo "discovery_server: 20 jobs, each once, split $used: 1 passed, 0 failed"

#!/usr/bin/env bash
# Discovery through a Fast DDS Discovery Server on loopback, no multicast:
# fast-discovery-server, three asered and two analysts' clients, all CLIENTs
# of it (tests/service/fastdds-ds-client.xml, the deployed
# deploy/fastdds-discovery-server.xml with 127.0.0.1). 20 jobs: every one
# ends once, SUCCEEDED, and they spread over the servers.
source "$(dirname "$0")/lib.sh"
ASERED=$1
CLIENT=$2
SRC=$3
DOMAIN=181
PORT=11881
MODEL=$SRC/examples/hammerand3.json
sed "s/PORT_PLACEHOLDER/$PORT/" "$SRC/tests/service/fastdds-ds-node.xml" > "$tmp/node.xml"
sed "s/PORT_PLACEHOLDER/$PORT/" "$SRC/tests/service/fastdds-ds-client.xml" > "$tmp/client.xml"
# The deployed template differs from the test's client profile only where it must.
grep -q "<discoveryProtocol>CLIENT</discoveryProtocol>" "$SRC/deploy/fastdds-discovery-server.xml" ||
  fail "the deployed profile is not a discovery client"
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
  grep -q "ds-srv$k" "$tmp/servers.txt" || fail "ds-srv$k not discovered:" "$tmp/servers.txt" "$tmp/ds.log"
done
jobs=()
for who in ana ben; do
  for i in $(seq 10); do
    jobs+=("$("$CLIENT" --domain $DOMAIN --profile "$tmp/client.xml" --client-id $who --detach reduce "$MODEL" --order 2)")
  done
done
[ ${#jobs[@]} = 20 ] || fail "${#jobs[@]} jobs submitted"
# Every job ends (3-state reductions: within a second or two).
for _ in $(seq 40); do
  "$CLIENT" --domain $DOMAIN --profile "$tmp/client.xml" --client-id ana jobs --all > "$tmp/all.txt"
  [ "$(grep -c ' succeeded ' "$tmp/all.txt")" -ge 20 ] && break
  sleep 0.25
done
for j in "${jobs[@]}"; do
  [ "$(grep -c "^$j " "$tmp/all.txt")" = 1 ] || fail "job $j not listed once:" "$tmp/all.txt"
  grep "^$j " "$tmp/all.txt" | grep -q succeeded || fail "job $j did not succeed:" "$tmp/all.txt"
done
used=$(grep -o "ds-srv[123]" "$tmp/all.txt" | sort | uniq -c | tr -s ' ' | tr '\n' ';')
[ "$(grep -o "ds-srv[123]" "$tmp/all.txt" | sort -u | wc -l)" -ge 2 ] ||
  fail "all 20 jobs on one server: $used"
# None ran twice: the servers' own counts add up to 20.
done_total=$("$CLIENT" --domain $DOMAIN --profile "$tmp/client.xml" --json servers |
  python3 -c 'import json,sys; print(sum(s["jobs_done"] for s in json.load(sys.stdin)["servers"]))')
[ "$done_total" = 20 ] || fail "the servers ran $done_total jobs, not 20"
echo "discovery_server: 20 jobs, each once, split $used: 1 passed, 0 failed"

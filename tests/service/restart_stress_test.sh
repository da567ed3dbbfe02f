#!/usr/bin/env bash
# 1000 jobs through a server killed (kill -9) and restarted on its journal 5
# times at random moments, on domain 182 (loopback, the built-in
# configuration): four clients run 250 one-job commands each, one after
# another, while it happens. Every command must end with its result (it waits
# for the restart), and the journal must hold each of the 1000 jobs once,
# SUCCEEDED, under its client: nothing lost, no id run to two ends.
set -euo pipefail
ASERED=$1
CLIENT=$2
SRC=$3
DOMAIN=182
MODEL=$SRC/examples/hammerand3.json
tmp=$(mktemp -d)
server_pid=""
client_pids=()
cleanup() {
  [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null || true
  for p in "${client_pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
start() { "$ASERED" --domain $DOMAIN --id stress-srv --workers 2 --retain-results 2000 --state-dir "$tmp/state" 2>>"$tmp/server.log" & server_pid=$!; }
start
PER_CLIENT=${PER_CLIENT:-250}
KILLS=${KILLS:-5}
TOTAL=$((4 * PER_CLIENT))
for k in 1 2 3 4; do
  (
    for i in $(seq $PER_CLIENT); do
      if "$CLIENT" --domain $DOMAIN --client-id "c$k" --timeout 20 --wait-for-restart 30 --json \
          reduce "$MODEL" --order 1 > "$tmp/c$k.$i.json" 2> "$tmp/c$k.$i.err"; then
        echo ok >> "$tmp/c$k.outcomes"
      else
        echo "failed $i: $(tail -1 "$tmp/c$k.$i.err")" >> "$tmp/c$k.outcomes"
      fi
    done
  ) &
  client_pids+=($!)
done
# The kills at random moments within the first 0.25 s x PER_CLIENT (the
# commands take about 0.45 s each here, four at once), each restarted 0.3 s
# later.
t0=$(date +%s.%N)
for at in $(python3 -c "import random; print(*sorted(round(random.uniform(2, 0.25 * $PER_CLIENT), 2) for _ in range($KILLS)))"); do
  now=$(python3 -c "import time; print(time.time() - $t0)")
  sleep "$(python3 -c "print(max(0.5, $at - $now))")"
  kill -KILL "$server_pid"; wait "$server_pid" 2>/dev/null || true
  sleep 0.3
  start
done
for p in "${client_pids[@]}"; do wait "$p"; done
client_pids=()
kill -TERM "$server_pid"; wait "$server_pid" || true; server_pid=""
fails=$(cat "$tmp"/c*.outcomes | grep -vc '^ok$' || true)
python3 - "$tmp" "$fails" "$TOTAL" <<'PY'
import glob, json, sqlite3, sys
tmp, fails, total = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ids = {}
for f in glob.glob(tmp + "/c*.*.json"):
    client = f.split("/")[-1].split(".")[0]
    try:
        doc = json.load(open(f))
    except ValueError:
        continue  # a command that failed (no document)
    ids[doc["job_id"]] = client
assert len(ids) == total - fails, f"{len(ids)} distinct job ids in {total - fails} results"
rows = sqlite3.connect(tmp + "/state/asered.db").execute("SELECT job_id, client_id, state FROM jobs").fetchall()
by_id = {}
for job, client, state in rows:
    by_id.setdefault(job, []).append((client, state))
for job, client in ids.items():
    assert by_id.get(job) == [(client, 2)], f"job {job} of {client} in the journal: {by_id.get(job)}"
print(f"{len(ids)} results, each once in the journal, SUCCEEDED ({len(rows)} rows in all)")
PY
[ "$fails" = 0 ] || { echo "FAIL: $fails commands did not end with a result:"; grep -v '^ok$' "$tmp"/c*.outcomes | head; exit 1; }
restarts=$(grep -c "interrupted jobs to run again" "$tmp/server.log")
echo "restart_stress: $KILLS kills, $restarts journal read-backs, $TOTAL of $TOTAL jobs ended once: 1 passed, 0 failed"

#!/usr/bin/env bash
# Envelope studies over several servers on loopback (server/study_points.h):
# prints two tables for docs/benchmarks.md.
#  A. a 200-point study of the Goland wing ([H] form, 20 states, order 10) on
#     8 servers with one worker each: each wave's wall time and the spread of
#     jobs over the servers, against the same study --embedded (the same
#     jobs' numerics run one after another in one process, one BLAS thread:
#     what the jobs themselves cost). Two measures of the time per job beyond
#     the jobs: (wall - embedded / P) / jobs, P = min(servers, cores), the
#     wall time the distribution adds to a perfect spread of the same work
#     over the cores there are; and (k wall - sum run) / jobs, each server's
#     idle time between its jobs (run = a job's own wall time on its server;
#     with more servers than cores both are dilated by the sharing);
#  B. a 16-point study of a generated wing (goland planform, 80 elements,
#     200 modes, 3 lags: 1000 states, order 10) on 1 and on 2 servers with one
#     worker and one BLAS thread each: the study's wall time and the speed-up.
# Both with --no-flutter: the flutter comparison of the family (a sweep of
# the full model's eigenvalues) runs on the coordinating server alone.
# Usage: study_scaling.sh BUILD_DIR [A|B|AB]   (domains 230, 231)
set -euo pipefail
BUILD=$(cd "$1" && pwd)
PARTS=${2:-AB}
SRC=$(cd "$(dirname "$0")/../.." && pwd)
export FASTRTPS_DEFAULT_PROFILES_FILE=$SRC/deploy/fastdds-loopback.xml
export OPENBLAS_NUM_THREADS=1
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
CLIENT=$BUILD/ase-client

servers() {  # servers DOMAIN COUNT: start them, wait until all are announced
  local d=$1 k=$2 i
  for i in $(seq "$k"); do
    "$BUILD/asered" --domain "$d" --workers 1 --id "s$i" 2>"$tmp/s$d-$i.log" &
    pids+=("$!")
  done
  for _ in $(seq 80); do
    [ "$("$CLIENT" --domain "$d" --json --timeout 2 servers 2>/dev/null | grep -c '"id"')" -ge "$k" ] && return 0
    sleep 0.25
  done
  echo "servers on domain $d did not come up" >&2
  exit 1
}
stop_servers() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
}
report() {  # report DOC.json SERVERS WALL_S [EMBEDDED.json]
  python3 - "$@" <<'EOF'
import json, os, sys
d = json.load(open(sys.argv[1])); k = int(sys.argv[2]); wall = float(sys.argv[3])
e = json.load(open(sys.argv[4])) if len(sys.argv) > 4 else None
P = min(k, os.cpu_count())
print("  study: %d points, order %d, %d server(s): %.2f s from the command's start to its end (job %.2f s)"
      % (len(d["points"]), d["order"], k, wall, d["timings"]["job_s"]))
if e:
    print("  --embedded, one process: job %.2f s" % e["timings"]["job_s"])
    print("  | wave | jobs | wall s | embedded s | beyond embedded / %d, ms per job | sum of run s | idle per server, ms per job | jobs per server |" % P)
    print("  |---|---:|---:|---:|---:|---:|---:|---|")
else:
    print("  | wave | jobs | wall s | sum of run s | idle per server, ms per job | jobs per server |")
    print("  |---|---:|---:|---:|---:|---|")
for name in ("points", "checks"):
    w = d["waves"][name]
    idle = (k * w["wall_s"] - w["run_s"]) / w["jobs"] * 1e3
    spread = ", ".join("%s %d" % kv for kv in sorted(w["jobs_per_server"].items()))
    if e:
        ew = e["waves"][name]["wall_s"]
        beyond = (w["wall_s"] - ew / P) / w["jobs"] * 1e3
        print("  | %s | %d | %.2f | %.2f | %.2f | %.2f | %.2f | %s |" % (name, w["jobs"], w["wall_s"], ew, beyond,
                                                                 w["run_s"], idle, spread))
    else:
        print("  | %s | %d | %.2f | %.2f | %.2f | %s |" % (name, w["jobs"], w["wall_s"], w["run_s"], idle, spread))
EOF
}
now() { date +%s.%N; }

"$CLIENT" generate goland -o "$tmp/goland.json" >/dev/null
if [[ $PARTS == *A* ]]; then
  echo "A. 200 points of the Goland wing (20 states) on 8 servers, one worker each"
  "$CLIENT" --embedded --json study "$tmp/goland.json" --speeds 60:200:200 --order 10 --no-flutter > "$tmp/a-embedded.json"
  servers 230 8
  t0=$(now)
  "$CLIENT" --domain 230 --timeout 600 --json study "$tmp/goland.json" --speeds 60:200:200 --order 10 --no-flutter \
    > "$tmp/a.json"
  report "$tmp/a.json" 8 "$(echo "$(now) - $t0" | bc)" "$tmp/a-embedded.json"
  stop_servers
fi
if [[ $PARTS == *B* ]]; then
  echo '{"elements": 80}' > "$tmp/p80.json"
  "$CLIENT" generate goland --params "$tmp/p80.json" --modes 200 --lags 3 --output-kind displacement \
    -o "$tmp/wing.json" >/dev/null
  for k in 1 2; do
    echo "B. 16 points of a 1000-state wing on $k server(s), one worker and one BLAS thread each"
    servers 231 "$k"
    t0=$(now)
    "$CLIENT" --domain 231 --timeout 3600 --json study "$tmp/wing.json" --speeds 60:120:16 --order 10 --no-flutter \
      > "$tmp/b$k.json"
    wall=$(echo "$(now) - $t0" | bc)
    report "$tmp/b$k.json" "$k" "$wall"
    eval "wall_$k=$wall"
    stop_servers
  done
  echo "B. speed-up of 2 servers over 1: $(echo "scale=3; $wall_1 / $wall_2" | bc)"
fi

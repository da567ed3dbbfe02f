#!/usr/bin/env bash
# Envelope studies over several servers (server/study_points.h), domain 188,
# loopback only:
#  1. a 15-point speed study of the Goland wing on three servers: its points
#     and the family's 29 checks ran on at least two of them, each once, and the family equals the one
#     --embedded computes in one process (the same numerics); interpolation
#     error at the midpoints below 0.9 V_f and the family's flutter speed;
#     the points are in the owner's job list with the study id;
#  2. a study started with --detach, one of its point servers killed with
#     kill -9 midway: the study ends SUCCEEDED, read by a new client process
#     after the starting one has exited; every point exactly once, the dead
#     server's unfinished points ran elsewhere (attempts 2);
#  4. an analyze study over three Mach models (the strip generator with the
#     Prandtl-Glauert factor, not compressible aerodynamics): the flutter
#     boundary, each Mach's sweep an analyze job on some server, equal to
#     that model's own analyze job;
#  5. the coordinating server killed with kill -9 midway and restarted on
#     its --state-dir: the study (its journal's row) runs on and ends
#     SUCCEEDED, read by a new client, every point once; the points listed
#     as ended before the kill keep their server and one submission (taken
#     from their servers' retained results, not run again);
#  6. 'study cancel': the study ends CANCELLED and its points in flight are
#     cancelled with it (none left queued or running);
#  7. a study whose points queue behind another analyst's long jobs: each
#     point waits where it is (attempts 1), not moved for silence;
#  3. another analyst's single job submitted during a 200-point study starts
#     when the job running on its server ends (the study queues at most
#     workers + 1 points per server; the fair queue puts a client who joins
#     ahead of one just served).
source "$(dirname "$0")/lib.sh"
ASERED=$1
CLIENT=$2
SRC=$3
DOMAIN=188
fail_log=$tmp/a.log

start_server() {  # start_server NAME
  "$ASERED" --domain $DOMAIN --id "$1" --workers 1 --state-dir "$tmp/state-$1" 2>"$tmp/$1.log" &
  pids+=("$!")
  eval "pid_$1=$!"
}
for s in a b c; do start_server "$s"; done
wait_for_servers '"id": "c"'
wait_for_servers '"id": "b"'
wait_for_servers '"id": "a"'

# --- 1. the Goland study on three servers ------------------------------------
"$CLIENT" generate goland -o "$tmp/goland.json" >/dev/null
"$CLIENT" --domain $DOMAIN --client-id ann --timeout 60 --json study "$tmp/goland.json" --speeds 60:200:15 --order 10 \
  > "$tmp/s1.json" 2>"$tmp/s1.err" || fail "study on three servers" "$tmp/s1.err"
"$CLIENT" --embedded --json study "$tmp/goland.json" --speeds 60:200:15 --order 10 > "$tmp/e1.json" 2>"$tmp/e1.err" ||
  fail "embedded study" "$tmp/e1.err"
"$CLIENT" --domain $DOMAIN --client-id ann --json jobs > "$tmp/jobs.json" 2>&1 || fail "jobs" "$tmp/jobs.json"
python3 - "$tmp/s1.json" "$tmp/e1.json" "$tmp/jobs.json" <<'EOF' || fail "study on three servers: checks"
import json, sys
d, e, jobs = (json.load(open(p)) for p in sys.argv[1:4])
pts = d["points"]
assert len(pts) == 15, len(pts)
ids = [p["job_id"] for p in pts]
assert len(set(ids)) == 15 and all(i.endswith(".p%d" % k) for k, i in enumerate(ids)), ids
servers = {p["server"] for p in pts}
print("points per server:", {s: sum(p["server"] == s for p in pts) for s in sorted(servers)})
assert len(servers) >= 2, servers
# The same numerics in one process: the family to 1e-8 of its largest entry
# (the points' bases from BLAS runs with other thread counts differ in the
# last digits only), the errors to 1e-6 relative.
for M in "ABCD":
    for k in range(15):
        a, b = d["family"][M][k], e["family"][M][k]
        scale = max(abs(x) for row in b for x in row) or 1.0
        worst = max(abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb))
        assert worst <= 1e-8 * scale, (M, k, worst, scale)
for p, q in zip(pts, e["points"]):
    assert abs(p["error"] - q["error"]) <= 1e-6 * q["error"] + 1e-12, (p["value"], p["error"], q["error"])
# Order 10 (the aligned family), cubic interpolation at the midpoints below 0.9 V_f (136.764 m/s,
# flutter.h): at most 1.8e-3 relative H-infinity error (parametric_test).
vf = d["flutter"]["full"]["value"]
assert abs(vf - 136.764) < 0.05, vf
for m in d["midpoints"]:
    print("midpoint V = %.0f: cubic %.2e linear %.2e" % (m["value"], m["cubic_error"], m["linear_error"]))
    if m["value"] < 0.9 * vf:
        assert m["cubic_error"] < 0.02, m
fam = d["flutter"]["family"]["value"]
assert abs(fam - vf) / vf < 0.005, (fam, vf)
print("flutter: full %.3f, family %.3f m/s" % (vf, fam))
# The family's checks: a second wave, N grid points + N - 1 midpoints.
checks = [p["check"] for p in pts] + d["midpoints"]
assert len({c["job_id"] for c in checks}) == 29 and all(".c" in c["job_id"] for c in checks), checks[:2]
print("checks per server:", {s: sum(c["server"] == s for c in checks) for s in sorted({c["server"] for c in checks})})
assert len({c["server"] for c in checks}) >= 2
listed = [j for j in jobs["jobs"] if j["study_id"] == d["job_id"]]
assert len(listed) == 15 + 29, len(listed)
assert all(j["kind"] == "reduce" and j["state"] == "succeeded" for j in listed), listed[:2]
EOF
# The study's document and one point's and one check's (fetched as the jobs
# they are) validate against idl/result-schema.json.
sid=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["job_id"])' "$tmp/s1.json")
"$CLIENT" --domain $DOMAIN --client-id ann --json result "$sid.p3" > "$tmp/p3.json" 2>"$tmp/p3.err" || fail "result of a point" "$tmp/p3.err"
"$CLIENT" --domain $DOMAIN --client-id ann --json result "$sid.c20" > "$tmp/c20.json" 2>"$tmp/c20.err" || fail "result of a check" "$tmp/c20.err"
python3 - "$SRC/idl/result-schema.json" "$tmp/s1.json" "$tmp/p3.json" "$tmp/c20.json" <<'EOF' || fail "schema of the study's documents"
import json, sys, jsonschema
schema = json.load(open(sys.argv[1]))
v = jsonschema.Draft202012Validator(schema)
for path, layout in zip(sys.argv[2:], ("study", "study_point", "study_check")):
    doc = json.load(open(path))
    errors = list(jsonschema.Draft202012Validator(schema["$defs"][layout]).iter_errors(doc)) or list(v.iter_errors(doc))
    assert not errors, (layout, errors[0].message[:300])
    print("schema:", layout, "ok")
p = json.load(open(sys.argv[3]))
assert p["study_point"]["index"] == 3 and 12 <= p["study_point"]["basis_columns"] <= 20, p["study_point"]
c = json.load(open(sys.argv[4]))
assert c["study_check"]["index"] == 20 and len(c["study_check"]["errors"]) == 4, c["study_check"]
EOF
echo "1. study on three servers: ok"

# --- 2. --detach, a point server killed, a new client reads the result ------
cat > "$tmp/p80.json" <<'EOF'
{"elements": 80}
EOF
"$CLIENT" generate goland --params "$tmp/p80.json" --modes 80 --lags 2 -o "$tmp/wing.json" >/dev/null
study=$("$CLIENT" --domain $DOMAIN --client-id ann --server a --detach study "$tmp/wing.json" --speeds 60:126:24 \
          --order 8 --no-flutter --frequency-points 40 2>"$tmp/s2.err") || fail "detached study" "$tmp/s2.err"
[ -n "$study" ] || fail "detached study: no id printed" "$tmp/s2.err"
# One second in: every server holds two points of the 24 (workers + 1) and
# has ended one or two, so b has points in flight when it is killed.
sleep 1
kill -KILL "$pid_b"; wait "$pid_b" 2>/dev/null || true; reaped "$pid_b"
"$CLIENT" --domain $DOMAIN --client-id ann --timeout 300 --json study result "$study" > "$tmp/s2.json" 2>"$tmp/s2r.err" ||
  fail "the detached study after kill -9 of b" "$tmp/s2r.err"
python3 - "$tmp/s2.json" <<'EOF' || fail "the detached study after kill -9 of b: checks"
import json, sys
d = json.load(open(sys.argv[1]))
pts = d["points"]
assert len(pts) == 24 and [p["job_id"].rsplit(".p", 1)[1] for p in pts] == [str(k) for k in range(24)], pts
print("points:", [(p["server"], p["attempts"]) for p in pts])
moved = [p for p in pts if p["attempts"] > 1]
assert moved, "no point was run again after b was killed"
assert all(p["server"] != "b" for p in moved), moved
assert d["server"] == "a", d["server"]
EOF
echo "2. detached study, kill -9 of a point server: ok"

# --- 3. another analyst during a 200-point study -----------------------------
# ann's 200-point study of a generated 80-state wing (200 point jobs, then 399
# check jobs, about 10 s) on the three servers; bob's single job, submitted during it, starts
# when the job running on its server ends: no job of ann's starts on that
# server between bob's arrival and bob's start (one worker; the study keeps
# one point queued per worker, and a client who joins the fair queue goes
# ahead of one just served, server/fair_queue.h).
start_server b
wait_for_servers '"id": "b"'
echo '{"elements": 20}' > "$tmp/p20.json"
"$CLIENT" generate goland --params "$tmp/p20.json" --modes 20 --lags 2 -o "$tmp/wing80.json" >/dev/null
"$CLIENT" --domain $DOMAIN --client-id ann --timeout 300 --json study "$tmp/wing80.json" --speeds 60:126:200 \
  --order 10 --no-flutter > "$tmp/s3.json" 2>"$tmp/s3.err" &
study_client=$!
pids+=("$study_client")
sleep 2
"$CLIENT" --domain $DOMAIN --client-id bob --json reduce "$tmp/wing80.json" --order 10 > "$tmp/bob.json" \
  2>"$tmp/bob.err" || fail "bob's job during the study" "$tmp/bob.err"
wait "$study_client" || fail "the 200-point study" "$tmp/s3.err"
reaped "$study_client"
python3 - "$tmp/s3.json" "$tmp/bob.json" <<'EOF' || fail "bob's wait"
import json, sys
d, b = (json.load(open(p)) for p in sys.argv[1:3])
assert len(d["points"]) == 200 and len(d["midpoints"]) == 199, (len(d["points"]), len(d["midpoints"]))
jobs = [(p["server"], p["started_unix_s"], p["run_s"]) for p in d["points"]]
jobs += [(p["check"]["server"], p["check"]["started_unix_s"], p["check"]["run_s"]) for p in d["points"]]
jobs += [(m["server"], m["started_unix_s"], m["run_s"]) for m in d["midpoints"]]
t = b["timings"]
start, wait, srv = t["started_unix_s"], t["queue_wait_s"], b["server"]
arrived = start - wait
mine = sorted((s0, r) for s, s0, r in jobs if s == srv)
assert mine and mine[0][0] < arrived < mine[-1][0], "bob's job did not arrive during the study on its server"
between = [j for j in mine if arrived < j[0] < start]
running = [s0 + r for s0, r in mine if s0 <= arrived < s0 + r]
rest = max(running) - arrived if running else 0.0
runs = sorted(r for _, _, r in jobs)
print("bob arrived on %s with %d of ann's jobs there; waited %.3f s, the running job had %.3f s left; "
      "ann's jobs %.3f s (median), %.3f s (longest)" % (srv, len(mine), wait, rest, runs[len(runs) // 2], runs[-1]))
assert not between, "ann's jobs started on %s while bob's waited: %s" % (srv, between)
# Its wait is what was left of the running job, and the dispatch (0.2 s
# of slack for a loaded machine).
assert wait <= rest + 0.2, (wait, rest)
EOF
echo "3. another analyst during a 200-point study: ok"

# --- 4. an analyze study over a Mach axis ------------------------------------
for M in 0 0.5 0.7; do "$CLIENT" generate goland --mach $M -o "$tmp/m$M.json" >/dev/null; done
# With --order 10, also the reduced family over the 3 x 40 (Mach, V) points
# (point and check jobs on the servers) and its flutter point at each Mach.
"$CLIENT" --domain $DOMAIN --client-id ann --timeout 120 --json study "$tmp/m0.json" --mach-models "$tmp/m0.5.json,$tmp/m0.7.json" \
  --mach 0,0.5,0.7 --do analyze --speeds 60:250:40 --order 10 > "$tmp/s4.json" 2>"$tmp/s4.err" || fail "analyze study" "$tmp/s4.err"
"$CLIENT" --domain $DOMAIN --client-id ann study "$tmp/m0.json" --mach-models "$tmp/m0.5.json,$tmp/m0.7.json" \
  --mach 0,0.5,0.7 --do analyze --speeds 60:250:40 > "$tmp/s4.txt" 2>&1 || fail "analyze study (text)" "$tmp/s4.txt"
grep -q "flutter boundary over 3 Mach numbers" "$tmp/s4.txt" || fail "analyze study: no boundary printed" "$tmp/s4.txt"
for M in 0 0.5 0.7; do
  "$CLIENT" --embedded --json analyze "$tmp/m$M.json" --sweep V --from 60 --to 250 --points 40 > "$tmp/a$M.json"
done
python3 - "$SRC/idl/result-schema.json" "$tmp/s4.json" "$tmp/a0.json" "$tmp/a0.5.json" "$tmp/a0.7.json" <<'EOF' || fail "analyze study: checks"
import json, sys, jsonschema
schema = json.load(open(sys.argv[1]))
d = json.load(open(sys.argv[2]))
errors = list(jsonschema.Draft202012Validator(schema["$defs"]["study_analyze"]).iter_errors(d))
errors = errors or list(jsonschema.Draft202012Validator(schema).iter_errors(d))
assert not errors, errors[0].message[:300]
b = d["boundary"]
assert [x["mach"] for x in b] == [0, 0.5, 0.7], b
speeds = [x["flutter"]["speed"] for x in b]
print("flutter boundary:", [(x["mach"], round(x["flutter"]["speed"], 2), round(x["flutter"]["frequency"], 2), x["server"]) for x in b])
# Each Mach's sweep is that model's own analyze job: the same flutter point.
for x, path in zip(b, sys.argv[3:]):
    own = json.load(open(path))["flutter"]
    assert abs(x["flutter"]["speed"] - own["speed"]) <= 1e-9 * own["speed"], (x, own)
# Prandtl-Glauert raises the lift slope: the flutter speed falls with Mach
# (136.76 m/s at M = 0, flutter.h's Goland value).
assert abs(speeds[0] - 136.764) < 0.05 and speeds[0] > speeds[1] > speeds[2], speeds
assert len({x["server"] for x in b}) >= 2, b
assert all(x["job_id"].endswith(".a%d" % k) for k, x in enumerate(b)), b
# The family (order 10, aligned) over the 120 points: its flutter point at
# each Mach within 0.5 % of the sweep's (parametric_test measures 1.2e-3 to
# 3.4e-3 on 15 speeds from 60 to 200 m/s).
f = d["family_study"]
assert len(f["points"]) == 120 and len(f["midpoints"]) == 117 and len(f["family"]["A"]) == 120, len(f["points"])
assert [p["mach"] for p in f["points"][::40]] == [0, 0.5, 0.7], [p["mach"] for p in f["points"][::40]]
assert len({p["job_id"] for p in f["points"]}) == 120 and len({p["server"] for p in f["points"]}) >= 2
for x in b:
    print("Mach %.1f: flutter %.3f m/s, family %.3f m/s (%.2e)" % (x["mach"], x["flutter"]["speed"], x["family"]["value"],
                                                                x["family"]["relative_error"]))
    assert x["family"]["relative_error"] < 0.005, x
EOF
echo "4. analyze study over three Mach models: ok"

# --- 4b. a synthesize study: [N]'s laws at three q, spread over the servers --
"$CLIENT" generate goland --modes 5 --lags 2 --form nasa -o "$tmp/plant.json" >/dev/null
"$CLIENT" --domain $DOMAIN --client-id ann --timeout 120 --json study "$tmp/plant.json" --q 11000:13000:3 \
  --do synthesize --order 4 --ru 1e-5 --methods lqg,reoptimized > "$tmp/s4b.json" 2>"$tmp/s4b.err" ||
  fail "synthesize study" "$tmp/s4b.err"
"$CLIENT" --embedded --json synthesize "$tmp/plant.json" --order 4 --ru 1e-5 --methods lqg,reoptimized \
  --design-q 12000 > "$tmp/syn12.json" 2>"$tmp/syn12.err" || fail "synthesize at 12000 Pa" "$tmp/syn12.err"
python3 - "$SRC/idl/result-schema.json" "$tmp/s4b.json" "$tmp/syn12.json" <<'EOF' || fail "synthesize study: checks"
import json, sys, jsonschema
schema = json.load(open(sys.argv[1]))
d, own = json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
errors = list(jsonschema.Draft202012Validator(schema["$defs"]["study_synthesize"]).iter_errors(d))
errors = errors or list(jsonschema.Draft202012Validator(schema).iter_errors(d))
assert not errors, errors[0].message[:300]
pts = d["points"]
assert [p["design_q"] for p in pts] == [11000, 12000, 13000], pts
assert all(p["job_id"].endswith(".s%d" % k) for k, p in enumerate(pts)), [p["job_id"] for p in pts]
assert len({p["server"] for p in pts}) >= 2, [p["server"] for p in pts]
# The point at 12000 Pa is the synthesize job at 12000 Pa (another process,
# the same numerics): the same J to 1e-6.
for a, b in zip(pts[1]["designs"], own["designs"]):
    assert a["method"] == b["method"] and abs(a["J"] - b["J"]) <= 1e-6 * abs(b["J"]), (a, b)
sched = [s for s in d["schedules"] if s["method"] == "reoptimized"]
assert sched and sched[0]["stable_at"] == 3 and len(sched[0]["A"]) == 3, d["schedules"]
print("synthesize study:", [(p["design_q"], p["server"], [round(x["J_over_J_lqg"], 4) for x in p["designs"]]) for p in pts])
EOF
echo "4b. synthesize study: ok"

# --- 5. the coordinator killed and restarted on its journal ------------------
study=$("$CLIENT" --domain $DOMAIN --client-id ann --server a --detach study "$tmp/wing.json" --speeds 60:126:24 \
          --order 8 --no-flutter --frequency-points 40 2>"$tmp/s5.err") || fail "detached study (5)" "$tmp/s5.err"
# Its job list two seconds in (a client's own view, taken while a runs),
# then kill -9 of the coordinator.
sleep 1
"$CLIENT" --domain $DOMAIN --client-id ann --json jobs 2>/dev/null > "$tmp/j5.json" || echo '{"jobs": []}' > "$tmp/j5.json"
kill -KILL "$pid_a"; wait "$pid_a" 2>/dev/null || true; reaped "$pid_a"
cp "$tmp/j5.json" "$tmp/before-kill.json"
start_server a
"$CLIENT" --domain $DOMAIN --client-id ann --timeout 300 --json study result "$study" > "$tmp/s5.json" 2>"$tmp/s5r.err" ||
  fail "the study after kill -9 and restart of its coordinator" "$tmp/s5r.err" "$tmp/a.log"
python3 - "$tmp/s5.json" "$tmp/before-kill.json" "$study" <<'EOF' || fail "the study after its coordinator's restart: checks" "$tmp/a.log"
import json, sys
d = json.load(open(sys.argv[1]))
before = {j["job_id"]: j for j in json.load(open(sys.argv[2]))["jobs"] if j["study_id"] == sys.argv[3]}
pts = d["points"]
assert len(pts) == 24 and [p["job_id"].rsplit(".p", 1)[1] for p in pts] == [str(k) for k in range(24)], pts
ended = [p for p in pts if before.get(p["job_id"], {}).get("state") == "succeeded"]
print("points ended before the kill (as listed): %d, taken back from: %s" % (len(ended), sorted({p["server"] for p in ended})))
for p in ended:  # the same run: its server, submitted once
    assert p["server"] == before[p["job_id"]]["server"] and p["attempts"] == 1, (p, before[p["job_id"]])
assert d["server"] == "a", d["server"]
EOF
echo "5. the coordinator killed and restarted: ok"

# --- 6. study cancel -----------------------------------------------------------
study=$("$CLIENT" --domain $DOMAIN --client-id ann --detach study "$tmp/wing.json" --speeds 60:126:24 \
          --order 8 --no-flutter --frequency-points 40 2>"$tmp/s6.err") || fail "detached study (6)" "$tmp/s6.err"
sleep 1.5
"$CLIENT" --domain $DOMAIN --client-id ann study cancel "$study" > "$tmp/c6.txt" 2>&1 || fail "study cancel" "$tmp/c6.txt"
"$CLIENT" --domain $DOMAIN --client-id ann --json study status "$study" > "$tmp/st6.json" 2>&1 || true
grep -qi "cancelled" "$tmp/st6.json" || fail "the cancelled study's status" "$tmp/st6.json"
sleep 2
"$CLIENT" --domain $DOMAIN --client-id ann --json jobs > "$tmp/j6.json"
python3 - "$tmp/j6.json" "$study" <<'EOF' || fail "points left after the study's cancel" "$tmp/j6.json"
import json, sys
pts = [j for j in json.load(open(sys.argv[1]))["jobs"] if j["study_id"] == sys.argv[2]]
states = [j["state"] for j in pts]
print("after the cancel:", {s: states.count(s) for s in sorted(set(states))})
assert pts and all(s in ("succeeded", "cancelled") for s in states), states
assert len(pts) < 24, "every point had run: the cancel came too late to test anything"
EOF
echo "6. study cancel: ok"
# --- 7. a study queued behind another analyst's long jobs -------------------
# bob's dense reductions of a 2009-state FE wing (several seconds each) hold
# the workers of b and c; ann's 5-point study, coordinated by a, queues
# points behind them for longer than the 5 s a running point may be silent.
# A queued point is waited for where it is, not moved (study_points.cpp):
# every point once (attempts 1), none "not heard of". (Measured without that
# rule: 3 of 5 points moved after 5.1 s, attempts 2.)
"$CLIENT" generate fe-wing --states 2000 -o "$tmp/fe.json" >/dev/null
for s in b c; do
  "$CLIENT" --domain $DOMAIN --client-id bob --server $s --detach reduce "$tmp/fe.json" --order 10 --path dense \
    > "$tmp/bob-$s.id" 2>"$tmp/s7.err" || fail "bob's job on $s" "$tmp/s7.err"
done
sleep 1
: > "$tmp/before7"
for s in a b c; do grep -c "not heard of for" "$tmp/$s.log" >> "$tmp/before7" || true; done
t7=$(date +%s.%N)
"$CLIENT" --domain $DOMAIN --client-id ann --server a --timeout 120 --json study "$tmp/goland.json" --speeds 60:100:5 \
  --order 4 --no-flutter > "$tmp/s7.json" 2>"$tmp/s7.err" || fail "a study behind bob's jobs" "$tmp/s7.err"
t7=$(python3 -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$t7" "$(date +%s.%N)")
: > "$tmp/after7"
for s in a b c; do grep -c "not heard of for" "$tmp/$s.log" >> "$tmp/after7" || true; done
cmp -s "$tmp/before7" "$tmp/after7" || fail "a queued point was taken for a silent one" "$tmp"/[abc].log
python3 - "$tmp/s7.json" "$t7" <<'EOF' || fail "a study behind bob's jobs: checks"
import json, sys
pts, wall = json.load(open(sys.argv[1]))["points"], float(sys.argv[2])
print("behind bob's jobs: study %.1f s, points (server, attempts):" % wall, [(p["server"], p["attempts"]) for p in pts])
assert all(p["attempts"] == 1 for p in pts), pts
# Exercised: points waited on b and c past the 5 s a running point may be
# silent (the points themselves take 0.1 s; measured 9.0 s).
assert wall > 5.5, "bob's jobs did not hold the points past 5 s (the study took %.1f s)" % wall
assert {"b", "c"} & {p["server"] for p in pts}, "no point waited behind bob's jobs"
EOF
echo "7. a study queued behind another analyst's long jobs: ok"

# Samples the coordinators took themselves, and points that went silent (study_points.cpp).
grep -h "taken by the poll\|not heard of for" "$tmp"/[abc].log || true

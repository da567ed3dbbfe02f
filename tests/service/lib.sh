# What the process tests' bash scripts share (crash_test.sh,
# discovery_server_test.sh, isolation_test.sh, security_test.sh,
# service_test.sh), sourced first by each:
#   source "$(dirname "$0")/lib.sh"
# It sets strict mode, makes the temporary folder $tmp, and removes it on exit
# after killing the processes the script listed in `pids` (and has not
# reaped). Calls only ase-client ($CLIENT, on $DOMAIN: wait_for_servers),
# which the script sets before it polls. Not a test of its own.
set -euo pipefail

tmp=$(mktemp -d)
# Processes this script started and that may still run: `pids+=($!)` after
# starting one, `reaped PID` once it has been waited for (its id may be reused).
pids=()

reaped() {
  local keep=() p
  for p in "${pids[@]}"; do [ "$p" = "$1" ] || keep+=("$p"); done
  pids=("${keep[@]}")
}

cleanup() {
  # bash 5.2 runs the parent's EXIT trap in a forked child that a signal
  # reaches before it has exec'd; such a child must not kill the script's
  # processes or remove $tmp (restart_stress.py's docstring).
  [ "$BASHPID" = "$$" ] || return 0
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$tmp"
  # Processes killed with SIGKILL leave their Fast DDS shared-memory segments
  # (64 MiB each) in /dev/shm, which is RAM; this removes those no live
  # process holds.
  fastdds shm clean >/dev/null 2>&1 || true
}
trap cleanup EXIT

# fail MESSAGE [FILE...]: prints "FAIL: MESSAGE" and the FILEs (what was
# wrong), then the last 20 lines of $fail_log when the script names a log
# that exists, and exits 1.
fail_log=""
fail() {
  echo "FAIL: $1"
  shift
  [ $# -eq 0 ] || cat "$@"
  [ -n "$fail_log" ] && [ -f "$fail_log" ] && tail -20 "$fail_log"
  exit 1
}

# wait_for_servers PATTERN: until the live servers' announcements
# (`ase-client --json servers` on $DOMAIN) match the grep PATTERN, at most
# 80 polls 0.25 s apart (20 s). Returns 0 either way: the caller's next
# check says what is missing.
wait_for_servers() {
  for _ in $(seq 80); do
    "$CLIENT" --domain $DOMAIN --json --timeout 2 servers 2>/dev/null | grep -q "$1" && return 0
    sleep 0.25
  done
}

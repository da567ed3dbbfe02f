#!/usr/bin/env bash
# Proves with packets which interfaces each shipped Fast DDS configuration
# uses. Re-executes itself in a private network namespace (unshare -n) with
# its own /dev/shm (unshare -m + tmpfs), where a veth pair (d0, 192.0.2.10/24)
# stands in for a LAN card: nothing it sends can leave the namespace.
#
# For every loopback configuration the project ships (deploy/fastdds-loopback.xml
# by FASTRTPS_DEFAULT_PROFILES_FILE and by --profile, the configuration built in
# code when neither is given, and ase-client --embedded with each) a real job
# runs between asered and ase-client and must succeed while tcpdump sees zero
# packets on d0. Then that a profile's settings are in effect:
#  - a UDP-only profile (fastdds-udp-only.xml here: no SHM) by --profile and by
#    the environment variable: the job's user data is on lo (unicast to the
#    user-traffic ports), no SHM segment exists, nothing is on d0;
#  - the loopback profile: a 64 MiB SHM segment exists (Fast DDS's built-in
#    SHM segment is 0.5 MiB);
#  - the LAN profile (deploy/fastdds-lan.xml): multicast discovery reaches d0,
#    the 64 MiB SHM segment exists, and the job succeeds;
#  - a profile file with no default participant profile, or a missing one, is
#    refused with a message naming it (never a silent fall-back).
#
# usage: isolation_test.sh ASERED ASE_CLIENT SOURCE_DIR
# Needs root (network namespaces), unshare, ip and tcpdump; exits 77 (skipped)
# without them. Domains 140-149.

if [ -z "${ASE_ISOLATION_NETNS:-}" ]; then
  for tool in unshare ip tcpdump mount; do
    command -v "$tool" >/dev/null || { echo "SKIP: $tool not installed"; exit 77; }
  done
  [ "$(id -u)" -eq 0 ] || { echo "SKIP: needs root for a network namespace"; exit 77; }
  exec unshare -n -m --propagation private env ASE_ISOLATION_NETNS=1 bash "$0" "$@"
fi

# In the namespace: strict mode, $tmp and the clean-up of the processes
# started (lib.sh).
source "$(dirname "$0")/lib.sh"
ASERED=$1
CLIENT=$2
SRC=$3
LOOPBACK_XML=$SRC/deploy/fastdds-loopback.xml
LAN_XML=$SRC/deploy/fastdds-lan.xml
UDP_XML=$SRC/tests/service/fastdds-udp-only.xml
MODEL=$SRC/examples/hammerand3.json
unset FASTRTPS_DEFAULT_PROFILES_FILE

# The namespace: lo, and a veth pair without IPv6 (no router solicitations or
# MLD reports: every packet on d0 is then one the programs caused).
mount -t tmpfs -o size=2g tmpfs /dev/shm
sysctl -qw net.ipv6.conf.default.disable_ipv6=1
sysctl -qw net.ipv6.conf.all.disable_ipv6=1
ip link set lo up
ip link add d0 type veth peer name d1
ip addr add 192.0.2.10/24 dev d0
ip link set d1 up
ip link set d0 up

# Here a failed check is counted and the run goes on, so that every
# configuration is reported (lib.sh's fail would stop at the first).
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# start_capture IFACE FILE [FILTER...]: tcpdump in the background, returns once
# it is listening. --immediate-mode: without it libpcap hands packets over a
# ring block at a time (when full or after its timeout), and packets still in
# the kernel's block when SIGINT stops tcpdump are never written: a case of
# 1-2 s then counted 0 packets of 8 the kernel had seen ("0 packets captured,
# 8 packets received by filter"), 1 run in 4 here, which would also hide a leak.
start_capture() {
  local iface=$1 file=$2
  shift 2
  tcpdump -i "$iface" -n --immediate-mode -U -w "$file" "$@" 2>"$file.log" &
  pids+=($!)
  capture_pid=$!
  for _ in $(seq 100); do
    grep -q "listening on" "$file.log" 2>/dev/null && return 0
    sleep 0.05
  done
  echo "tcpdump on $iface did not start: $(cat "$file.log")"
  exit 1
}
stop_capture() {
  kill -INT "$1" 2>/dev/null || true
  wait "$1" 2>/dev/null || true
}
count() { tcpdump -n -r "$1" 2>/dev/null | wc -l; }

# user_data_filter DOMAIN: unicast UDP to the user-traffic ports of a domain on
# 127.0.0.1 (RTPS port mapping: 7400 + 250 d + 11 + 2 p, so the odd ports).
user_data_filter() {
  local base=$((7411 + 250 * $1))
  echo "udp and dst host 127.0.0.1 and dst portrange $base-$((base + 64)) and udp[2:2] & 1 = 1"
}

# shm_segments: sizes in bytes of Fast DDS's SHM segments (not the port or lock
# files) in this namespace's private /dev/shm.
shm_max_segment() {
  local max=0 s
  for f in /dev/shm/fastrtps_*; do
    [ -e "$f" ] || continue
    case "$f" in *_el|*_sl|*port*|*.lock) continue ;; esac
    s=$(stat -c %s "$f")
    [ "$s" -gt "$max" ] && max=$s
  done
  echo "$max"
}

# run_case NAME DOMAIN SERVER ENV SERVER_ARGS CLIENT_ARGS
#   SERVER: "server" to start an asered, "embedded" for ase-client --embedded;
#   ENV: an assignment for both programs, or "none"; *_ARGS: extra flags.
# Leaves the d0 and lo-user-data packet counts and the largest SHM segment in
# case_d0, case_lo_data, case_shm; fails the case if the job does not succeed.
run_case() {
  local name=$1 domain=$2 mode=$3 env_kv=$4 server_args=$5 client_args=$6
  local d0=$tmp/$name.d0.pcap lo=$tmp/$name.lo.pcap server=""
  rm -rf /dev/shm/fastrtps_* 2>/dev/null || true
  start_capture d0 "$d0"
  local d0_pid=$capture_pid
  start_capture lo "$lo" udp
  local lo_pid=$capture_pid
  local envs=()
  [ "$env_kv" != none ] && envs=("$env_kv")
  if [ "$mode" = server ]; then
    # shellcheck disable=SC2086
    env "${envs[@]}" "$ASERED" --domain "$domain" --id "iso-$name" $server_args \
      2>"$tmp/$name.server.log" &
    server=$!
    pids+=("$server")
  else
    client_args="--embedded $client_args"
  fi
  # shellcheck disable=SC2086
  if ! env "${envs[@]}" "$CLIENT" --domain "$domain" --timeout 30 --json $client_args \
      reduce "$MODEL" --order 2 --alpha 1000 >"$tmp/$name.json" 2>"$tmp/$name.client.err"; then
    fail "$name: the job did not succeed: $(cat "$tmp/$name.client.err")"
  elif ! grep -q '"order": 2' "$tmp/$name.json"; then
    fail "$name: no order-2 result in the document"
  fi
  case_shm=$(shm_max_segment)
  if [ -n "$server" ]; then
    kill -TERM "$server"
    wait "$server" || fail "$name: asered exited with $?: $(cat "$tmp/$name.server.log")"
    grep "transports:" "$tmp/$name.server.log" || true
  fi
  sleep 0.5
  stop_capture "$d0_pid"
  stop_capture "$lo_pid"
  case_d0=$(count "$d0")
  case_lo_data=$(tcpdump -n -r "$lo" "$(user_data_filter "$domain")" 2>/dev/null | wc -l)
  case_lo_all=$(count "$lo")
  echo "$name: packets on d0 $case_d0, user-data packets on lo $case_lo_data, largest SHM segment $case_shm B"
}

expect_no_leak() {
  [ "$case_d0" -eq 0 ] || {
    fail "$1: $case_d0 packets left loopback on d0:"
    tcpdump -n -r "$tmp/$1.d0.pcap" 2>/dev/null | head -5
  }
}
readonly SHM_64M=67108864

# 1. Every loopback configuration the project ships: nothing on d0, job works.
ENV_XML="FASTRTPS_DEFAULT_PROFILES_FILE=$LOOPBACK_XML"
run_case xml-env 140 server "$ENV_XML" "" ""
expect_no_leak xml-env
[ "$case_shm" -ge $SHM_64M ] || fail "xml-env: the profile's 64 MiB SHM segment is not in effect ($case_shm B)"

run_case xml-profile 141 server none "--profile $LOOPBACK_XML" "--profile $LOOPBACK_XML"
expect_no_leak xml-profile
[ "$case_shm" -ge $SHM_64M ] || fail "xml-profile: the profile's 64 MiB SHM segment is not in effect ($case_shm B)"

run_case code-default 142 server none "" ""
expect_no_leak code-default
[ "$case_shm" -ge $SHM_64M ] || fail "code-default: the 64 MiB SHM segment is not in effect ($case_shm B)"

run_case embedded-env 143 embedded "$ENV_XML" "" ""
# (--embedded picks its own private domain; the d0 count covers every domain.)
expect_no_leak embedded-env
run_case embedded-code 144 embedded none "" ""
expect_no_leak embedded-code
run_case embedded-profile 145 embedded none "" "--profile $LOOPBACK_XML"
expect_no_leak embedded-profile

# The programs used on their own, as in the issue's reproduction: a server
# alone, and `ase-client servers` alone, with the XML profile.
rm -f "$tmp/alone.pcap"
start_capture d0 "$tmp/alone.pcap"
alone_pid=$capture_pid
FASTRTPS_DEFAULT_PROFILES_FILE=$LOOPBACK_XML "$ASERED" --domain 146 --id alone 2>/dev/null &
server=$!
pids+=("$server")
sleep 3
FASTRTPS_DEFAULT_PROFILES_FILE=$LOOPBACK_XML "$CLIENT" --domain 146 --timeout 2 servers >"$tmp/alone.txt" || true
kill -TERM "$server"
wait "$server" || true
sleep 0.5
stop_capture "$alone_pid"
n=$(count "$tmp/alone.pcap")
echo "asered alone + ase-client servers (XML by env): packets on d0 $n"
[ "$n" -eq 0 ] || fail "asered/ase-client servers alone: $n packets on d0"
grep -q alone "$tmp/alone.txt" || fail "ase-client servers did not list the server: $(cat "$tmp/alone.txt")"

# 2. A profile's settings are in effect: UDP only -> the job's data on lo.
for how in profile env; do
  if [ $how = profile ]; then
    run_case udp-$how 147 server none "--profile $UDP_XML" "--profile $UDP_XML"
  else
    run_case udp-$how 148 server "FASTRTPS_DEFAULT_PROFILES_FILE=$UDP_XML" "" ""
  fi
  expect_no_leak udp-$how
  if [ "$case_lo_data" -eq 0 ]; then
    fail "udp-$how: no user data on lo ($case_lo_all UDP packets in all): the UDP-only profile is not in effect"
    tcpdump -n -r "$tmp/udp-$how.lo.pcap" 2>/dev/null | awk '{print $5}' | sort | uniq -c | head -20
  fi
  [ "$case_shm" -eq 0 ] || fail "udp-$how: an SHM segment of $case_shm B exists under a UDP-only profile"
done

# 3. The LAN profile: multicast discovery on the LAN interface, its SHM segment.
run_case lan 149 server none "--profile $LAN_XML" "--profile $LAN_XML"
[ "$case_d0" -gt 0 ] || fail "lan: no discovery on d0: the LAN profile's UDP transport is not in effect"
[ "$case_shm" -ge $SHM_64M ] || fail "lan: the profile's 64 MiB SHM segment is not in effect ($case_shm B)"

# 4. Profiles that would not apply are refused, naming the file.
cat >"$tmp/no-default.xml" <<'XML'
<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="not_default">
      <rtps><useBuiltinTransports>false</useBuiltinTransports></rtps>
    </participant>
  </profiles>
</dds>
XML
for bad in "$tmp/no-default.xml" "$tmp/missing.xml"; do
  code=0
  timeout 20 "$ASERED" --domain 149 --profile "$bad" 2>"$tmp/bad.err" || code=$?
  [ "$code" -ne 0 ] && [ "$code" -ne 124 ] || fail "asered --profile $bad was accepted (exit $code)"
  grep -q "$(basename "$bad")" "$tmp/bad.err" || fail "the error does not name $bad: $(cat "$tmp/bad.err")"
  code=0
  FASTRTPS_DEFAULT_PROFILES_FILE=$bad "$CLIENT" --domain 149 --timeout 1 servers 2>"$tmp/bad.err" >/dev/null || code=$?
  [ "$code" -ne 0 ] || fail "ase-client with FASTRTPS_DEFAULT_PROFILES_FILE=$bad was accepted"
  grep -q "$(basename "$bad")" "$tmp/bad.err" || fail "the client's error does not name $bad: $(cat "$tmp/bad.err")"
done

if [ "$failures" -ne 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "PASS: loopback configurations put 0 packets on d0; profiles are in effect"

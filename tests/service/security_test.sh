#!/usr/bin/env bash
# DDS Security on domain 183 (loopback only): a team keystore
# (deploy/security/keystore.sh) with a server, analysts alice and bob, an
# observer; outsiders with no credentials, with an identity of another CA,
# and with permissions of another permissions CA.
#  1. alice submits and gets her result; bob can neither read it (his
#     permissions refuse a reader in alice's partition, and his own readers
#     get nothing of hers), nor cancel her running job, nor replace her model;
#     the observer lists her jobs and cannot read a result;
#  2. every outsider discovers no server and cannot submit; one with
#     permissions not signed by the team's permissions CA does not even start;
#  3. the 8 bytes of a distinctive value in a published model never appear
#     in a loopback packet; without security they do (so the check can fail);
#  4. keystore.sh remove: the revoked analyst is still served by the server
#     that started before the removal, and refused once it restarts;
#  5. forged servers: an analyst's permissions refuse its writer on
#     ase/server; a server identity of another CA announcing the smallest id
#     is not listed and gets no job; in the open domain a forger is listed
#     by `servers` (all the open domain can promise: see docs/team-server.md).
source "$(dirname "$0")/lib.sh"
ASERED=$1
CLIENT=$2
PROBE=$3
SRC=$4
DOMAIN=183
OPEN_DOMAIN=184
KS="$SRC/deploy/security/keystore.sh"
MODEL=$SRC/examples/hammerand3.json
fail_log=$tmp/server.log

ks=$tmp/team
"$KS" init "$ks" >/dev/null
"$KS" add "$ks" sec-server --role server >/dev/null
"$KS" add "$ks" alice >/dev/null
"$KS" add "$ks" bob >/dev/null
"$KS" add "$ks" auditor --role observer >/dev/null
# Another team's CAs, and an "alice" of theirs (CN=alice, as ours).
"$KS" init "$tmp/rogue" >/dev/null
"$KS" add "$tmp/rogue" alice >/dev/null
# bob's real identity with permissions for alice's partition signed by the
# rogue permissions CA, which the enclave also trusts: valid to itself.
mkdir -p "$tmp/forged/alice"
cp "$ks/bob/"{identity_ca.cert.pem,cert.pem,key.pem,crl.pem,role} "$tmp/forged/alice/"
cp "$tmp/rogue/public/"{permissions_ca.cert.pem,governance.p7s} "$tmp/forged/alice/"
sed 's/CN=alice,/CN=bob,/' "$ks/alice/permissions.xml" >"$tmp/forged/alice/permissions.xml"
openssl smime -sign -text -in "$tmp/forged/alice/permissions.xml" -out "$tmp/forged/alice/permissions.p7s" \
  -signer "$tmp/rogue/public/permissions_ca.cert.pem" -inkey "$tmp/rogue/private/permissions_ca.key.pem"
# (the probe's verdict is the last line of its stdout.)
# bob's enclave with those permissions but the team's permissions CA.
cp -r "$ks/bob" "$tmp/tampered-bob"
cp "$tmp/forged/alice/permissions.p7s" "$tmp/tampered-bob/permissions.p7s"

start_server() {
  "$ASERED" --domain $DOMAIN --id sec-server --workers 2 --security "$ks/sec-server" 2>>"$tmp/server.log" &
  server_pid=$!
  pids+=($server_pid)
  for _ in $(seq 100); do
    "$CLIENT" --domain $DOMAIN --security "$ks/alice" --timeout 1 servers 2>/dev/null | grep -q sec-server && return
    sleep 0.2
  done
  fail "the secure server did not come up"
}
start_server
alice() { "$CLIENT" --domain $DOMAIN --security "$ks/alice" "$@"; }
bob() { "$CLIENT" --domain $DOMAIN --security "$ks/bob" "$@"; }

# 1. alice's work is hers.
alice --json reduce "$MODEL" --order 2 >"$tmp/alice.json" || fail "alice's reduce"
grep -q '"order": 2' "$tmp/alice.json" || fail "alice's result: $(head -c 200 "$tmp/alice.json")"
job=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["job_id"])' "$tmp/alice.json")
if bob --timeout 3 result "$job" >"$tmp/bob_result.txt" 2>&1; then fail "bob read alice's result"; fi
if bob --timeout 3 status "$job" >/dev/null 2>&1; then fail "bob read alice's status"; fi
bob --timeout 3 jobs >"$tmp/bob_jobs.txt" 2>&1 || true
grep -q "$job" "$tmp/bob_jobs.txt" && fail "bob's job list shows alice's job"
"$CLIENT" --domain $DOMAIN --security "$ks/bob" --client-id alice --timeout 2 result "$job" 2>"$tmp/posing.err" &&
  fail "bob posed as alice"
grep -q "is not the identity of the security enclave" "$tmp/posing.err" || fail "posing: $(cat "$tmp/posing.err")"
alice_hex=ase/client/$(printf alice | od -An -v -tx1 | tr -d ' \n')
for probe in "status $alice_hex" "result $alice_hex" "status ase/client/*" "result ase/client/*"; do
  set -- $probe
  out=$("$PROBE" $DOMAIN "$ks/bob" "ase/job/$1" "$2" 1 | tail -1) && rc=0 || rc=$?
  [ $rc -eq 3 ] || fail "bob's reader of ase/job/$1 in $2 was not refused: $out"
done
# A running job of alice's: bob's cancel does not touch it.
python3 "$SRC/tests/service/big_model.py" "$tmp/big.json"
long=$(alice --detach sweep "$tmp/big.json" --points 30) || fail "alice's detached sweep"
sleep 1
bob --timeout 3 cancel "$long" >"$tmp/bob_cancel.txt" 2>&1 || true
alice --timeout 120 result "$long" >"$tmp/long.txt" 2>&1 || fail "alice's long job after bob's cancel: $(cat "$tmp/long.txt")"
grep -q "cancel" "$tmp/long.txt" && fail "bob's cancel reached alice's job"
# bob's model of alice's model id is his own; alice's jobs run hers.
python3 - "$tmp/two.json" <<'PY'
import json, sys
json.dump({"format": "ase-model/1", "name": "two",
           "state_space": {"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]], "D": [[0]]}},
          open(sys.argv[1], "w"))
PY
alice publish "$MODEL" --id wing >/dev/null || fail "alice's publish"
bob publish "$tmp/two.json" --id wing >/dev/null || fail "bob's publish"
alice --json reduce wing --order 1 >"$tmp/wing.json" || fail "alice's reduce of her published model"
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert len(d["hsv"]) == 3, d["hsv"]' "$tmp/wing.json" ||
  fail "alice's 'wing' was not her 3-state model"
# The observer lists alice's jobs, reads no result, submits nothing.
"$CLIENT" --domain $DOMAIN --security "$ks/auditor" jobs --all >"$tmp/audit.txt" || fail "the observer's job list"
grep -q "^$job .* alice " "$tmp/audit.txt" || fail "the observer does not list alice's job: $(cat "$tmp/audit.txt")"
out=$("$PROBE" $DOMAIN "$ks/auditor" ase/job/status "ase/client/*" 15 | tail -1) || fail "the observer's status reader: $out"
[[ $out =~ ^received\ [1-9] ]] || fail "the observer's status reader: $out"
out=$("$PROBE" $DOMAIN "$ks/auditor" ase/job/result "ase/client/*" 1 | tail -1) && rc=0 || rc=$?
[ $rc -eq 3 ] || fail "the observer's result reader was not refused: $out"
if "$CLIENT" --domain $DOMAIN --security "$ks/auditor" reduce "$MODEL" --order 1 2>"$tmp/audit.err"; then fail "the observer submitted"; fi
grep -q "is an observer" "$tmp/audit.err" || fail "observer submit: $(cat "$tmp/audit.err")"

# 2. Outsiders discover nothing and cannot submit.
outsider() {  # outsider WHAT ARGS...: discovers no server, gets no result
  local what=$1
  shift
  "$CLIENT" --domain $DOMAIN "$@" --timeout 3 servers >"$tmp/o.txt" 2>&1 || true
  grep -q sec-server "$tmp/o.txt" && fail "$what discovered the server"
  if "$CLIENT" --domain $DOMAIN "$@" --timeout 3 reduce "$MODEL" --order 1 >/dev/null 2>"$tmp/o.err"; then fail "$what submitted"; fi
  grep -q "no asered server" "$tmp/o.err" || fail "$what: $(cat "$tmp/o.err")"
  if "$CLIENT" --domain $DOMAIN "$@" --timeout 3 result "$job" >/dev/null 2>&1; then fail "$what read alice's result"; fi
}
outsider "a participant without credentials" --client-id alice
outsider "an alice of another identity CA" --security "$tmp/rogue/alice"
outsider "bob with alice's permissions from another permissions CA" --security "$tmp/forged/alice"
out=$("$PROBE" $DOMAIN "$tmp/forged/alice" ase/job/status "$alice_hex" 3 | tail -1) || fail "forged probe: $out"
[ "$out" = "received 0 samples from 0 writers" ] || fail "the forged participant received alice's statuses: $out"
if "$CLIENT" --domain $DOMAIN --security "$tmp/tampered-bob" --timeout 2 servers 2>"$tmp/tampered.err"; then
  fail "a participant with permissions not signed by its permissions CA started"
fi
grep -q "security enclave $tmp/tampered-bob" "$tmp/tampered.err" || fail "tampered: $(cat "$tmp/tampered.err")"
if "$CLIENT" --domain $DOMAIN --security "$tmp/nothing-here" servers 2>"$tmp/missing.err"; then fail "a missing enclave"; fi
grep -q "no such directory" "$tmp/missing.err" || fail "missing enclave: $(cat "$tmp/missing.err")"
rm "$tmp/tampered-bob/key.pem"
"$CLIENT" --domain $DOMAIN --security "$tmp/tampered-bob" servers 2>"$tmp/nokey.err" && fail "an enclave without a key"
grep -q "cannot read $tmp/tampered-bob/key.pem" "$tmp/nokey.err" || fail "no key: $(cat "$tmp/nokey.err")"

# 5a. Forged servers under Security. bob, an analyst, may not write
# ase/server: his own permissions refuse the writer (Fast DDS checks them
# locally, and each remote participant checks them again when it discovers
# the writer, SecurityManager::discovered_writer). A server identity of
# another team's CA announces "aaa-forged", the smallest id (servers leave a
# request without a target to the smallest live id): its authentication
# fails, so alice does not list it and her job goes to sec-server.
out=$("$PROBE" $DOMAIN "$ks/bob" announce aaa-forged 2 | tail -1) || true  # exit 3: refused
case $out in refused:*) ;; *) fail "bob's permissions let him announce a server: $out" ;; esac
"$KS" add "$tmp/rogue" evil-server --role server >/dev/null
"$PROBE" $DOMAIN "$tmp/rogue/evil-server" announce aaa-forged 8 >"$tmp/forger.out" 2>&1 &
forger=$!
pids+=($forger)
sleep 2
alice --json --timeout 3 servers >"$tmp/listed.json" || fail "alice's servers with a forger about"
grep -q aaa-forged "$tmp/listed.json" && fail "alice listed the forged server: $(cat "$tmp/listed.json")"
grep -q sec-server "$tmp/listed.json" || fail "alice did not list sec-server"
ASE_TRACE=1 alice reduce "$MODEL" --order 1 >/dev/null 2>"$tmp/forged-run.err" || fail "alice's job with a forger about"
grep -q "chose server sec-server" "$tmp/forged-run.err" || fail "alice's job: $(grep 'chose server' "$tmp/forged-run.err")"
wait $forger || fail "the rogue server's probe exited $?: $(tail -40 "$tmp/forger.out")"
grep -q "^announced [1-9]" "$tmp/forger.out" || fail "the rogue server did not announce: $(cat "$tmp/forger.out")"

# 3. Encrypted payloads: a model with A(1,1) = 1234.56789, published by a
# UDP-only client (a small sample), captured on lo.
python3 - "$tmp/marked.json" <<'PY'
import json, sys
json.dump({"format": "ase-model/1", "name": "marked",
           "state_space": {"A": [[-1234.56789, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]], "D": [[0]]}},
           open(sys.argv[1], "w"))
PY
marked_in() {  # marked_in PCAP: whether the 8 bytes of -1234.56789 are in it
  python3 - "$1" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
sys.exit(0 if struct.pack("<d", -1234.56789) in data else 1)
PY
}
capture() {  # capture PCAP DOMAIN ARGS...: publish the marked model, captured
  local pcap=$1 domain=$2
  shift 2
  tcpdump -i lo --immediate-mode -U -s 0 -w "$pcap" udp >/dev/null 2>&1 &
  local cap=$!
  pids+=($cap)
  sleep 1
  # The client's built-in transports (UDPv4 on loopback for a one-job
  # client), whatever profile the environment names: with the loopback
  # profile's shared memory the sample would not cross lo at all.
  env -u FASTRTPS_DEFAULT_PROFILES_FILE "$CLIENT" --domain "$domain" "$@" publish "$tmp/marked.json" --id marked \
    >/dev/null || fail "publish for the capture"
  env -u FASTRTPS_DEFAULT_PROFILES_FILE "$CLIENT" --domain "$domain" "$@" --json reduce marked --order 1 \
    >/dev/null || fail "reduce for the capture"
  sleep 0.5
  kill -INT $cap
  wait $cap 2>/dev/null || true
}
capture "$tmp/secure.pcap" $DOMAIN --security "$ks/alice"
[ -s "$tmp/secure.pcap" ] || fail "no packets captured"
marked_in "$tmp/secure.pcap" && fail "the marked value crossed loopback in clear with security on"
"$ASERED" --domain $OPEN_DOMAIN --id open-server --workers 1 2>"$tmp/open.log" &
open_pid=$!
pids+=($open_pid)
for _ in $(seq 100); do
  "$CLIENT" --domain $OPEN_DOMAIN --timeout 1 servers 2>/dev/null | grep -q open-server && break
  sleep 0.2
done
capture "$tmp/open.pcap" $OPEN_DOMAIN --client-id alice
# 5b. In the open domain anyone may announce a server: what a client can
# promise is to list every announcer it would send a job to.
"$PROBE" $OPEN_DOMAIN - announce aaa-forged 15 >"$tmp/open-forger.out" 2>&1 &
forger=$!
pids+=($forger)
listed=0
for _ in $(seq 10); do  # a newcomer may hear of it only at its next announcement
  "$CLIENT" --domain $OPEN_DOMAIN --client-id alice --json --timeout 3 servers >"$tmp/open-listed.json" 2>/dev/null || true
  if grep -q aaa-forged "$tmp/open-listed.json" && grep -q open-server "$tmp/open-listed.json"; then
    listed=1
    break
  fi
  sleep 1
done
[ $listed = 1 ] || fail "the open domain's forger and open-server were not both listed: $(cat "$tmp/open-listed.json")"
kill $forger
wait $forger 2>/dev/null || true
marked_in "$tmp/open.pcap" || fail "without security the marked value was not seen either: the check cannot fail"
kill $open_pid
packets() { tcpdump -r "$1" 2>/dev/null | wc -l; }
echo "capture: secure $(packets "$tmp/secure.pcap") packets, value absent; open $(packets "$tmp/open.pcap") packets, value present"

# 4. Removal: bob keeps a copy of his enclave (his machine); the keystore
# revokes him. The running server loaded its CRL at start (Fast DDS reads it
# once, PKIDH::validate_local_identity): bob is still served. Restarted, with
# the new CRL keystore.sh copied into its enclave, it refuses him.
mkdir "$tmp/bobs-machine"
cp -r "$ks/bob" "$tmp/bobs-machine/bob"
"$KS" remove "$ks" bob >/dev/null
[ ! -e "$ks/bob" ] || fail "remove left the enclave"
"$CLIENT" --domain $DOMAIN --security "$tmp/bobs-machine/bob" --timeout 5 reduce "$MODEL" --order 1 >/dev/null ||
  fail "the running server (started before the removal) refused bob already: docs/team-server.md says it does not"
kill -TERM $server_pid
wait $server_pid || fail "the secure server did not stop cleanly"
start_server
if "$CLIENT" --domain $DOMAIN --security "$tmp/bobs-machine/bob" --timeout 3 reduce "$MODEL" --order 1 >/dev/null 2>&1; then
  fail "the restarted server served the revoked bob"
fi
alice reduce "$MODEL" --order 1 >/dev/null || fail "alice after bob's removal"
kill -TERM $server_pid
wait $server_pid || fail "the secure server did not stop cleanly"
echo "security_processes: 1 passed, 0 failed"

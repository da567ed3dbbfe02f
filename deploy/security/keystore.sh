#!/usr/bin/env bash
# A team keystore for DDS Security (Fast DDS 2.9 built-in plugins), in the
# spirit of SROS2's `ros2 security create_keystore / create_enclave`:
#
#   keystore.sh init KEYSTORE [--days N] [--domains MIN-MAX]
#       identity CA, permissions CA, the signed governance, an empty CRL
#   keystore.sh add KEYSTORE NAME [--role server|analyst|observer] [--days N]
#       KEYSTORE/NAME/: key, certificate (CN=NAME), signed permissions, and
#       copies of the public CA certificates, governance and CRL: the
#       directory is all that `asered --security` / `ase-client --security`
#       needs, and can be copied to the identity's machine as it is
#   keystore.sh remove KEYSTORE NAME
#       revokes NAME's certificate (CRL), deletes KEYSTORE/NAME, and copies
#       the new CRL into every remaining enclave; see docs/team-server.md "Security for a
#       shared server" for when a removal takes effect
#   keystore.sh list KEYSTORE
#
# Keys are EC prime256v1 (ECDSA-SHA256, as SROS2's). The CA keys stay in
# KEYSTORE/private (mode 700): keep the keystore itself off the server.
#
# Permissions per role (partitions are dds::client_partition: "ase/client/"
# and the client id in hex, the client id being NAME):
#   server   publishes and reads every ase/* topic in every partition
#   analyst  writes requests, cancels and models, reads statuses and results,
#            in its own partition only; reads server announcements
#   observer reads statuses in every client partition and the announcements
#            (lists jobs; reads no result, writes nothing)
set -euo pipefail

die() { echo "keystore.sh: $*" >&2; exit 2; }
usage() { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

command -v openssl >/dev/null || die "openssl is not installed (apt-get install openssl)"

[ $# -ge 2 ] || usage
cmd=$1
ks=$2
shift 2

days=365
domains="0-232"
role=analyst

check_name() {
  local n=$1
  [[ $n =~ ^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$ ]] || die "name '$n': use letters, digits, '.', '_', '-' (at most 64, first a letter or digit)"
  [[ $n != public && $n != private ]] || die "name '$n' is reserved"
}

# The partition of a client id (dds::client_partition): "ase/client/" + hex.
partition_of() { printf 'ase/client/%s' "$(printf '%s' "$1" | od -An -v -tx1 | tr -d ' \n')"; }

sign() {  # sign IN OUT: S/MIME, signed by the permissions CA (what Fast DDS verifies)
  openssl smime -sign -text -in "$1" -out "$2" -signer "$ks/public/permissions_ca.cert.pem" \
    -inkey "$ks/private/permissions_ca.key.pem" 2>/dev/null || die "cannot sign $1"
}

utc() { date -u -d "$1" +%Y-%m-%dT%H:%M:%S; }

write_ca_config() {
  cat >"$ks/private/ca/openssl.cnf" <<CNF
[ ca ]
default_ca = team_ca
[ team_ca ]
dir = $ks/private/ca
database = \$dir/index.txt
new_certs_dir = \$dir/certs
serial = \$dir/serial
crlnumber = \$dir/crlnumber
certificate = $ks/public/identity_ca.cert.pem
private_key = $ks/private/identity_ca.key.pem
default_md = sha256
default_crl_days = 3650
policy = policy_any
unique_subject = no
copy_extensions = none
x509_extensions = identity_ext
[ policy_any ]
organizationName = optional
commonName = supplied
[ identity_ext ]
basicConstraints = critical, CA:false
keyUsage = critical, digitalSignature
CNF
}

case "$cmd" in
init)
  while [ $# -gt 0 ]; do
    case "$1" in
      --days) days=$2; shift 2 ;;
      --domains) domains=$2; shift 2 ;;
      *) die "init: unknown option $1" ;;
    esac
  done
  [[ $domains =~ ^([0-9]+)-([0-9]+)$ ]] || die "--domains MIN-MAX, e.g. 0-232"
  dmin=${BASH_REMATCH[1]} dmax=${BASH_REMATCH[2]}
  [ ! -e "$ks/public/identity_ca.cert.pem" ] || die "$ks is a keystore already"
  mkdir -p "$ks/public" "$ks/private/ca/certs"
  ks=$(cd "$ks" && pwd)
  chmod 700 "$ks/private"
  for ca in identity permissions; do
    openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
      -keyout "$ks/private/${ca}_ca.key.pem" -out "$ks/public/${ca}_ca.cert.pem" -days $((days * 10)) \
      -subj "/O=asered team/CN=asered $ca CA" \
      -addext "basicConstraints=critical,CA:true" -addext "keyUsage=critical,digitalSignature,keyCertSign,cRLSign" 2>/dev/null \
      || die "cannot make the $ca CA"
  done
  : >"$ks/private/ca/index.txt"
  echo 1000 >"$ks/private/ca/serial"
  echo 1000 >"$ks/private/ca/crlnumber"
  write_ca_config
  openssl ca -batch -config "$ks/private/ca/openssl.cnf" -gencrl -out "$ks/public/crl.pem" 2>/dev/null \
    || die "cannot make the CRL"
  # Governance: joining needs an authenticated, permitted identity; discovery
  # and liveliness are encrypted; every ase/* topic is access-controlled, its
  # payload encrypted (AES-GCM) and its submessages signed (GMAC, origin
  # authentication per receiver).
  cat >"$ks/governance.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
  sign "$ks/governance.xml" "$ks/public/governance.p7s"
  echo "$domains" >"$ks/private/domains"
  echo "keystore $ks: identity CA, permissions CA, governance for domains $domains"
  ;;

add)
  [ $# -ge 1 ] || usage
  name=$1
  shift
  while [ $# -gt 0 ]; do
    case "$1" in
      --role) role=$2; shift 2 ;;
      --days) days=$2; shift 2 ;;
      *) die "add: unknown option $1" ;;
    esac
  done
  check_name "$name"
  [[ $role == server || $role == analyst || $role == observer ]] || die "--role server, analyst or observer (not '$role')"
  [ -f "$ks/public/identity_ca.cert.pem" ] || die "$ks is not a keystore (keystore.sh init $ks)"
  ks=$(cd "$ks" && pwd)
  e="$ks/$name"
  [ ! -e "$e" ] || die "$name exists in $ks (keystore.sh remove $ks $name first)"
  IFS=- read -r dmin dmax <"$ks/private/domains"
  mkdir -p "$e"
  openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
    -keyout "$e/key.pem" -out "$e/request.csr" -subj "/O=asered team/CN=$name" 2>/dev/null || die "cannot make a key for $name"
  chmod 600 "$e/key.pem"
  openssl ca -batch -notext -config "$ks/private/ca/openssl.cnf" -days "$days" -in "$e/request.csr" \
    -out "$e/cert.pem" 2>/dev/null || { rm -rf "$e"; die "cannot sign the certificate of $name"; }
  rm -f "$e/request.csr"
  subject=$(openssl x509 -in "$e/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  own=$(partition_of "$name")
  not_before=$(utc "now - 1 minute")
  not_after=$(utc "now + $days days")
  rule() {  # rule publish|subscribe "TOPICS" "PARTITIONS" (patterns: no globbing here)
    local - t p
    set -f
    echo "      <allow_rule>"
    echo "        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>"
    echo "        <$1>"
    echo -n "          <topics>"; for t in $2; do echo -n "<topic>$t</topic>"; done; echo "</topics>"
    echo -n "          <partitions>"; for p in $3; do if [ "$p" = '""' ]; then echo -n "<partition></partition>"; else echo -n "<partition>$p</partition>"; fi; done; echo "</partitions>"
    echo "        </$1>"
    echo "      </allow_rule>"
  }
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">'
    echo '  <permissions>'
    echo "    <grant name=\"$name\">"
    echo "      <subject_name>$subject</subject_name>"
    echo "      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>"
    # One allow rule per topic group: Fast DDS 2.9 checks a topic's
    # partitions against the first rule naming the topic, all its criteria.
    case $role in
      server)
        rule publish "ase/*" '*'
        rule subscribe "ase/*" '*'
        ;;
      analyst)
        rule publish "ase/job/request ase/job/cancel ase/model" "$own"
        rule subscribe "ase/job/status ase/job/result" "$own"
        rule subscribe "ase/server" '""'
        ;;
      observer)
        rule subscribe "ase/job/status" 'ase/client/*'
        rule subscribe "ase/server" '""'
        ;;
    esac
    echo '      <default>DENY</default>'
    echo '    </grant>'
    echo '  </permissions>'
    echo '</dds>'
  } >"$e/permissions.xml"
  sign "$e/permissions.xml" "$e/permissions.p7s"
  cp "$ks/public/identity_ca.cert.pem" "$ks/public/permissions_ca.cert.pem" "$ks/public/governance.p7s" \
     "$ks/public/crl.pem" "$e/"
  echo "$role" >"$e/role"
  echo "$e: $role $name ($subject), valid until $not_after UTC"
  ;;

remove)
  [ $# -eq 1 ] || usage
  name=$1
  check_name "$name"
  ks=$(cd "$ks" && pwd)
  e="$ks/$name"
  [ -f "$e/cert.pem" ] || die "no identity $name in $ks"
  openssl ca -batch -config "$ks/private/ca/openssl.cnf" -revoke "$e/cert.pem" 2>/dev/null || die "cannot revoke $name"
  openssl ca -batch -config "$ks/private/ca/openssl.cnf" -gencrl -out "$ks/public/crl.pem" 2>/dev/null \
    || die "cannot make the CRL"
  rm -rf "$e"
  for d in "$ks"/*/; do
    [ -f "$d/role" ] && cp "$ks/public/crl.pem" "$d/crl.pem"
  done
  echo "$name revoked; the new CRL is in $ks/public/crl.pem and every enclave of $ks."
  echo "It takes effect for a participant when it starts with it: copy it to the server's enclave and restart asered."
  ;;

list)
  ks=$(cd "$ks" && pwd)
  for d in "$ks"/*/; do
    [ -f "$d/role" ] || continue
    n=$(basename "$d")
    until=$(openssl x509 -in "$d/cert.pem" -noout -enddate | sed 's/notAfter=//')
    printf '%-24s %-9s certificate valid until %s\n' "$n" "$(cat "$d/role")" "$until"
  done
  ;;
*) usage ;;
esac

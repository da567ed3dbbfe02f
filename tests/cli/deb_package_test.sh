#!/usr/bin/env bash
# The Debian package (`cpack -G DEB` in the build folder): its file list, its
# control data (dependencies from dpkg-shlibdeps, the conffile, the
# maintainer scripts that create the service user), and that the programs it
# holds run from an extracted copy.
set -euo pipefail
BUILD=$1
tmp=$(mktemp -d)
trap '[ "$BASHPID" = "$$" ] && rm -rf "$tmp"' EXIT  # not in a forked child (see tests/service/restart_stress.py)
(cd "$BUILD" && cpack -G DEB -B "$tmp" > "$tmp/cpack.log" 2>&1) || { cat "$tmp/cpack.log"; exit 1; }
deb=$(ls "$tmp"/asered_*.deb)
dpkg-deb -c "$deb" | awk '{print $6}' > "$tmp/files"
for f in ./usr/bin/asered ./usr/bin/ase-client ./usr/lib/systemd/system/asered.service ./etc/asered/fastdds.xml \
         ./usr/share/asered/fastdds-loopback.xml ./usr/share/asered/fastdds-lan.xml \
         ./usr/share/asered/examples/hammerand3.json ./usr/share/asered/security/keystore.sh ./usr/share/doc/asered/README.md ./usr/share/doc/asered/wire-contract.md \
         ./usr/share/doc/asered/docs/user-guide.md ./usr/share/doc/asered/docs/figures/reduce.png; do
  grep -qx "$f" "$tmp/files" || { echo "FAIL: $f is not in the package:"; cat "$tmp/files"; exit 1; }
done
dpkg-deb -I "$deb" > "$tmp/info"
grep -q "^ Depends:.*libfastrtps2.9" "$tmp/info" && grep -q "^ Depends:.*libsqlite3-0" "$tmp/info" &&
  grep -q "^ Depends:.*adduser" "$tmp/info" ||
  { echo "FAIL: the dependencies:"; cat "$tmp/info"; exit 1; }
dpkg-deb -e "$deb" "$tmp/control"
grep -qx "/etc/asered/fastdds.xml" "$tmp/control/conffiles" || { echo "FAIL: the profile is not a conffile"; exit 1; }
grep -q "adduser --system" "$tmp/control/postinst" || { echo "FAIL: postinst makes no service user"; exit 1; }
grep -q "^ExecStart=/usr/bin/asered .*--profile /etc/asered/fastdds.xml .*--state-dir /var/lib/asered" \
  <(dpkg-deb --fsys-tarfile "$deb" | tar -xO ./usr/lib/systemd/system/asered.service) ||
  { echo "FAIL: the unit does not run the packaged asered with its profile and state"; exit 1; }
dpkg-deb -x "$deb" "$tmp/root"
"$tmp/root/usr/bin/asered" --help | grep -q -- "--state-dir" || { echo "FAIL: the packaged asered does not run"; exit 1; }
"$tmp/root/usr/bin/ase-client" --help | grep -q -- "--failover" || { echo "FAIL: the packaged ase-client does not run"; exit 1; }
echo "deb_package: $(basename "$deb"), $(wc -l < "$tmp/files") entries, $(du -k "$deb" | cut -f1) KiB: 1 passed, 0 failed"

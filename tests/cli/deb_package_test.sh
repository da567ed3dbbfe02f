#!/usr/bin/env bash
# The Debian packages (`cpack -G DEB` in the build folder): asered's file
# list and control data (dependencies from dpkg-shlibdeps, the conffile, the
# maintainer scripts that create the service user), that the programs it
# holds run from an extracted copy; the client library's packages
# (libasered-client0.1, libasered-client-dev, python3-asered): their files,
# dependencies, and the Python module imported from the extracted files.
set -euo pipefail
BUILD=$1
tmp=$(mktemp -d)
trap '[ "$BASHPID" = "$$" ] && rm -rf "$tmp"' EXIT  # not in a forked child (see tests/service/restart_stress.py)
(cd "$BUILD" && cpack -G DEB -B "$tmp" > "$tmp/cpack.log" 2>&1) || { cat "$tmp/cpack.log"; exit 1; }
deb=$(ls "$tmp"/asered_*.deb)
lib_deb=$(ls "$tmp"/libasered-client0.1_*.deb)
dev_deb=$(ls "$tmp"/libasered-client-dev_*.deb)
py_deb=$(ls "$tmp"/python3-asered_*.deb)
# The client library's three packages: files where Debian expects them,
# dependencies on the runtime package at this version.
check_files() {
  dpkg-deb -c "$1" | awk '{print $6}' >"$tmp/f"
  shift
  for f in "$@"; do grep -qx "$f" "$tmp/f" || { echo "FAIL: $f is not in its package:"; cat "$tmp/f"; exit 1; }; done
}
check_files "$lib_deb" ./usr/lib/libasered-client.so.0.1.0
check_files "$dev_deb" ./usr/include/asered/client.h ./usr/lib/cmake/asered/asered-config.cmake \
  ./usr/lib/cmake/asered/asered-targets.cmake ./usr/lib/pkgconfig/asered-client.pc ./usr/lib/libasered-client.so \
  ./usr/share/asered/examples/cpp/reduce_example.cpp
check_files "$py_deb" ./usr/lib/python3/dist-packages/asered/__init__.py ./usr/share/asered/examples/python/reduce_niconet.py
dpkg-deb -c "$py_deb" | awk '{print $6}' >"$tmp/f"  # (grep -q on the pipe would break it: pipefail)
grep -q '^./usr/lib/python3/dist-packages/asered/_asered.cpython-.*\.so$' "$tmp/f" ||
  { echo "FAIL: no extension module in python3-asered"; exit 1; }
version=$(dpkg-deb -f "$deb" Version)
for d in "$dev_deb" "$py_deb"; do
  grep -q "libasered-client0.1 (= $version)" <<<"$(dpkg-deb -f "$d" Depends)" ||
    { echo "FAIL: $(basename "$d") does not depend on libasered-client0.1 (= $version)"; dpkg-deb -f "$d" Depends; exit 1; }
done
grep -q "python3-numpy" <<<"$(dpkg-deb -f "$py_deb" Depends)" || { echo "FAIL: python3-asered without python3-numpy"; exit 1; }
grep -q "libfastrtps2.9" <<<"$(dpkg-deb -f "$lib_deb" Depends)" || { echo "FAIL: the library's dependencies"; exit 1; }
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
# The packaged Python module imports (from the extracted files: the test
# installs nothing into the system).
dpkg-deb -x "$lib_deb" "$tmp/root"
dpkg-deb -x "$py_deb" "$tmp/root"
PYTHONPATH=$tmp/root/usr/lib/python3/dist-packages LD_LIBRARY_PATH=$tmp/root/usr/lib \
  /usr/bin/python3 -c "import asered, sys; assert asered.__file__.startswith('$tmp/root'), asered.__file__; asered.Model.state_space([[-1.0]], [[1.0]], [[1.0]])" ||
  { echo "FAIL: the packaged Python module does not import"; exit 1; }
echo "deb_package: $(basename "$deb"), $(wc -l < "$tmp/files") entries, $(du -k "$deb" | cut -f1) KiB; $(basename "$lib_deb"), $(basename "$dev_deb"), $(basename "$py_deb"): 1 passed, 0 failed"

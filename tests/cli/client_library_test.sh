#!/usr/bin/env bash
# The installed C++ client library (issue 34), as a user gets it:
#   client_library_test.sh BUILD_DIR ASERED SOURCE_DIR DOMAIN [SANITIZERS]
# installs the build tree into a temporary root (DESTDIR, the configured
# prefix), then checks that
#  - asered/client.h compiles alone and pulls in no Fast DDS, fastcdr,
#    nlohmann or project header (only the standard library and Eigen);
#  - the shared library exports only namespace asered;
#  - examples/cpp builds against the installed files with
#    find_package(asered CONFIG) and, separately, with pkg-config;
#  - both builds run against a real asered on loopback (domain DOMAIN):
#    publish, reduce with progress, read the reduced model, cancel a
#    running sweep, a bad option's message.
if [ -n "${5:-}" ]; then
  echo "skipped: a tree built with -fsanitize=$5 (its library needs a sanitized program)"
  exit 77
fi
source "$(dirname "$0")/../service/lib.sh"
build=$1
ASERED=$2
src=$3
DOMAIN=$4
CLIENT=$build/ase-client
fail_log=$tmp/asered.log

root=$tmp/root
DESTDIR=$root cmake --install "$build" >"$tmp/install.log" 2>&1 || fail "cmake --install failed" "$tmp/install.log"
prefix=$root$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$build/CMakeCache.txt")
libdir_rel=$(sed -n 's/^CMAKE_INSTALL_LIBDIR:PATH=//p' "$build/CMakeCache.txt")
lib=$prefix/$libdir_rel
for f in include/asered/client.h "$libdir_rel/cmake/asered/asered-config.cmake" \
         "$libdir_rel/cmake/asered/asered-targets.cmake" "$libdir_rel/pkgconfig/asered-client.pc"; do
  [ -e "$prefix/$f" ] || fail "not installed: $f" "$tmp/install.log"
done
ls "$lib"/libasered-client.so* >/dev/null 2>&1 || fail "libasered-client.so not installed" "$tmp/install.log"

# The header alone, and what it includes (g++ -H lists every header opened).
echo '#include <asered/client.h>' >"$tmp/alone.cpp"
g++ -std=c++17 -fsyntax-only -H -I"$prefix/include" -I/usr/include/eigen3 "$tmp/alone.cpp" 2>"$tmp/headers" ||
  fail "asered/client.h does not compile alone" "$tmp/headers"
if grep -E '^\.+ ' "$tmp/headers" | grep -v -E '/usr/include/(c\+\+|x86_64-linux-gnu|eigen3|linux|asm-generic)/|/usr/include/[A-Za-z0-9_-]+\.h$|/usr/lib/gcc/|asered/client\.h' >"$tmp/foreign"; then
  fail "asered/client.h pulls in headers beyond the standard library and Eigen:" "$tmp/foreign"
fi
grep -q -i -E 'fastdds|fastrtps|fastcdr|nlohmann' "$tmp/headers" && fail "asered/client.h pulls in DDS or JSON headers" "$tmp/headers"

# Exported symbols: namespace asered only (client/api/asered-client.map).
nm -D --defined-only "$lib/libasered-client.so" | awk '$2 ~ /[TWDBVR]/ {print $3}' | c++filt >"$tmp/symbols"
grep -v -E '^(asered::|typeinfo (name )?for asered::|vtable for asered::)' "$tmp/symbols" >"$tmp/other" || true
[ -s "$tmp/other" ] && fail "libasered-client.so exports more than namespace asered ($(wc -l <"$tmp/other") symbols):" "$tmp/other"
grep -q '^asered::Client::submit' "$tmp/symbols" || fail "asered::Client::submit is not exported" "$tmp/symbols"

# examples/cpp against the installed files: CMake package, then pkg-config.
cmake -S "$src/examples/cpp" -B "$tmp/ex" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >"$tmp/ex.log" 2>&1 ||
  fail "examples/cpp does not configure with find_package(asered)" "$tmp/ex.log"
cmake --build "$tmp/ex" >>"$tmp/ex.log" 2>&1 || fail "examples/cpp does not build against the installed package" "$tmp/ex.log"
grep -q "$root" "$tmp/ex/CMakeCache.txt" || fail "examples/cpp found another asered than the one installed here" "$tmp/ex/CMakeCache.txt"
export PKG_CONFIG_PATH=$lib/pkgconfig
# shellcheck disable=SC2046
g++ -std=c++17 -O1 "$src/examples/cpp/reduce_example.cpp" -o "$tmp/ex-pc" $(pkg-config --cflags --libs asered-client) \
  >"$tmp/pc.log" 2>&1 || fail "examples/cpp does not build with pkg-config asered-client" "$tmp/pc.log"

# Against a real server (the build tree's asered: the same code).
"$ASERED" --domain "$DOMAIN" --workers 2 --id libtest >"$tmp/asered.log" 2>&1 &
pids+=($!)
wait_for_servers libtest
export LD_LIBRARY_PATH=$lib
model=$src/examples/hammerand3.json
for ex in "$tmp/ex/reduce_example" "$tmp/ex-pc"; do
  "$ex" "$DOMAIN" "$model" >"$tmp/out" 2>&1 || fail "$(basename "$ex") failed" "$tmp/out"
  grep -q '^servers:.* libtest' "$tmp/out" || fail "$(basename "$ex"): no server listed" "$tmp/out"
  grep -q -E '^reduce .* on libtest: 3 -> 2 states; hsv( [0-9.e+-]+){3}$' "$tmp/out" ||
    fail "$(basename "$ex"): no 3 -> 2 reduction with 3 HSVs" "$tmp/out"
  grep -q -E '^sweep .*: cancelled' "$tmp/out" || fail "$(basename "$ex"): the sweep was not cancelled" "$tmp/out"
  grep -q -E "^bad option: reduce: .*--method.*fastest" "$tmp/out" || fail "$(basename "$ex"): no message naming --method" "$tmp/out"
  # ldd: the installed library, not the build tree's.
  ldd "$ex" >"$tmp/ldd"  # (to a file: grep -q would end the pipe early, and pipefail fail it)
  grep -q "$lib/libasered-client.so" "$tmp/ldd" || fail "$(basename "$ex") is not linked to the installed library" "$tmp/ldd"
done
echo "client library: installed, header alone, $(wc -l <"$tmp/symbols") exported symbols (asered:: only), examples/cpp by CMake and pkg-config, both ran against asered"

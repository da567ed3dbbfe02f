#!/usr/bin/env bash
# Regenerates the README's "Against SLICOT" table: the dense reduce job,
# SLICOT AB09AD and LAPACK DGEES on the same matrices in one run
# (tests/bench/slicot_compare.cpp). Installs Debian's libslicot-dev when it is
# missing, configures the build with it and builds the one program.
#
#   tests/bench/compare_peers.sh [--update-readme] [n ...]
#
# With --update-readme the table between the README's markers
# <!-- slicot-table:begin --> and <!-- slicot-table:end --> is replaced, with
# the date and the machine's CPU. Takes about 2 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
update=0
if [[ "${1:-}" == "--update-readme" ]]; then
  update=1
  shift
fi
if ! ls /usr/lib/*/libslicot.so* >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q libslicot-dev >/dev/null || { apt-get update -q >/dev/null && apt-get install -y -q libslicot-dev >/dev/null; }
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DASE_BUILD_TESTS=ON -DASE_BUILD_BENCHMARKS=ON >/dev/null
cmake --build build -j2 --target slicot_compare >/dev/null
out=$(build/tests/slicot_compare "$@")
echo "$out"
if [[ $update == 1 ]]; then
  cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
  header="Measured $(date -u +%Y-%m-%d) by \`tests/bench/compare_peers.sh\` on $(nproc) vCPU ${cpu}, OpenBLAS $(dpkg-query -W -f='${Version}' libopenblas0-pthread 2>/dev/null || echo '?') with 2 threads, SLICOT $(dpkg-query -W -f='${Version}' libslicot0 2>/dev/null || dpkg-query -W -f='${Version}' libslicot-dev 2>/dev/null || echo '?'):"
  TABLE="$header"$'\n\n'"$out" python3 - <<'PY'
import os, re
p = "README.md"
s = open(p).read()
begin, end = "<!-- slicot-table:begin -->", "<!-- slicot-table:end -->"
if begin not in s or end not in s:
    raise SystemExit("README.md has no slicot-table markers")
a = s.index(begin) + len(begin)
b = s.index(end)
s = s[:a] + "\n" + os.environ["TABLE"].rstrip() + "\n" + s[b:]
open(p, "w").write(s)
PY
  echo "README.md updated"
fi

#!/usr/bin/env bash
# Regenerates the comparison with the peers in docs/benchmarks.md, in one run:
#  - dense: the reduce job, SLICOT AB09AD and LAPACK DGEES on the same
#    matrices (tests/bench/slicot_compare.cpp);
#  - sparse: the low-rank balanced truncation and M-M.E.S.S. 3.0 on the rail
#    models (tests/bench/mess_compare.py, ../shared/peers/mmess-rail).
# Installs Debian's libslicot-dev and octave when they are missing, configures
# the build with SLICOT and builds the two programs.
#
#   tests/bench/compare_peers.sh [--update-readme] [n ...]
#
# With --update-readme (the option keeps its old name) the tables between the
# markers <!-- slicot-table:begin/end --> and <!-- mess-table:begin/end --> of
# docs/benchmarks.md are replaced, with the date and the machine's CPU. Takes
# about 4 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
update=0
if [[ "${1:-}" == "--update-readme" ]]; then
  update=1
  shift
fi
install() {  # Debian packages, quietly; apt-get update only when the install fails
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q --no-install-recommends "$@" >/dev/null ||
    { apt-get update -q >/dev/null && apt-get install -y -q --no-install-recommends "$@" >/dev/null; }
}
ls /usr/lib/*/libslicot.so* >/dev/null 2>&1 || install libslicot-dev
command -v octave >/dev/null || install octave
[[ -x /usr/bin/time ]] || install time
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DASE_BUILD_TESTS=ON -DASE_BUILD_BENCHMARKS=ON >/dev/null
cmake --build build -j2 --target slicot_compare sparse_benchmark >/dev/null
# As deploy/asered.service runs the server (huge pages for malloc), for both.
# The process column runs ase-client --embedded: loopback only, as every run here.
export FASTRTPS_DEFAULT_PROFILES_FILE="$PWD/deploy/fastdds-loopback.xml"
cmake --build build -j2 --target ase-client >/dev/null
dense=$(GLIBC_TUNABLES=glibc.malloc.hugetlb=1 build/tests/slicot_compare "$@")
echo "$dense"
sparse=$(python3 tests/bench/mess_compare.py)
echo "$sparse"
if [[ $update == 1 ]]; then
  cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
  machine="$(nproc) vCPU ${cpu}, OpenBLAS $(dpkg-query -W -f='${Version}' libopenblas0-pthread 2>/dev/null || echo '?') with 2 threads"
  on="Measured $(date -u +%Y-%m-%d) by \`tests/bench/compare_peers.sh\` on ${machine}"
  DENSE="$on, SLICOT $(dpkg-query -W -f='${Version}' libslicot0 2>/dev/null || dpkg-query -W -f='${Version}' libslicot-dev 2>/dev/null || echo '?'):"$'\n\n'"$dense" \
  SPARSE="$on, GNU Octave $(dpkg-query -W -f='${Version}' octave 2>/dev/null || echo '?'), M-M.E.S.S. 3.0 (median of 3, alternating):"$'\n\n'"$sparse" \
  python3 - <<'PY'
import os
p = "docs/benchmarks.md"
s = open(p).read()
for tag, text in (("slicot-table", os.environ["DENSE"]), ("mess-table", os.environ["SPARSE"])):
    begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
    if begin not in s or end not in s:
        raise SystemExit(f"{p} has no {tag} markers")
    a = s.index(begin) + len(begin)
    b = s.index(end)
    s = s[:a] + "\n" + text.rstrip() + "\n" + s[b:]
open(p, "w").write(s)
PY
  echo "docs/benchmarks.md updated"
fi

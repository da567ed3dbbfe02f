#!/usr/bin/env bash
# Installs every Debian 12 package the build, the tests and the benchmarks need.
# Idempotent and non-interactive: packages already present are skipped by apt.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev
  libopenblas-dev liblapacke-dev
  libsuitesparse-dev
  libmatio-dev
  # The MAT-file size check before matio (common/io/mat_check.h).
  zlib1g-dev
  nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libcli11-dev
  # asered's job journal (server/job_journal.h).
  libsqlite3-dev
  # The team keystore for DDS Security (deploy/security/keystore.sh).
  openssl
  # The isolation test (tests/service/isolation_test.sh): a network namespace
  # with a veth pair and packet captures on it and on lo.
  iproute2 tcpdump util-linux procps
  # SLICOT (AB13DD) beside the certified H-infinity norm in a test
  # (tests/reduction/slicot_hinf_test.cpp) and the dense peer benchmarks.
  libslicot-dev
  # The result documents' JSON Schema test (tests/service/result_schema_test.py).
  python3 python3-jsonschema
  # The Python module (python/: pybind11 over the client library), its
  # pytest suite (tests/python/) and example (examples/python/: Matplotlib).
  pybind11-dev python3-dev python3-numpy python3-scipy python3-pytest python3-matplotlib
  # The sanitizer trees and the fuzz targets (deploy/sanitize.sh,
  # deploy/fuzz.sh): clang with its ASan, UBSan, TSan and libFuzzer runtimes.
  clang-14 libclang-rt-14-dev
  # Figures (ase-client plot, client/plot/plot.h): gnuplot's cairo PNG/PDF and
  # SVG terminals, and the font the figures name.
  gnuplot-nox fonts-dejavu-core
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

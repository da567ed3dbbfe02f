#!/usr/bin/env bash
# The test command: build, then run every test (unit, reference-data and
# command-line tests) with ctest. Reference data is read from ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 900

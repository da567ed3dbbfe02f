#!/usr/bin/env bash
# The test command: build, then run every test (unit, reference-data and
# command-line tests) with ctest. Reference data is read from ../shared/data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
cd build
# Fast DDS shared-memory segments of processes that died without deleting
# their participant (the tests kill servers with SIGKILL) stay in /dev/shm,
# which is RAM: 68 of 64 MiB in one run of this suite, 18 GiB over a few
# days on this machine, until the kernel killed a test for memory. Removed
# before and after (only segments no live process holds).
fastdds shm clean >/dev/null 2>&1 || true
trap 'fastdds shm clean >/dev/null 2>&1 || true' EXIT
ctest --output-on-failure -j"$(nproc)" --timeout 900

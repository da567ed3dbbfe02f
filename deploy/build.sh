#!/usr/bin/env bash
# Installs the Debian packages (deploy/install-deps.sh) and builds into build/
# (Release): everything, or only the targets named (build.sh asered
# ase-client). Idempotent: reruns only rebuild what changed.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DASE_BUILD_TESTS=ON -DASE_BUILD_BENCHMARKS=ON >/dev/null
# With targets as arguments (the main job: asered ase-client), only those and
# what they link; without, everything (tests and benchmarks too).
if [ $# -gt 0 ]; then
  cmake --build build -j"$(nproc)" --target "$@"
else
  cmake --build build -j"$(nproc)"
fi

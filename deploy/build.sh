#!/usr/bin/env bash
# Installs the Debian packages (deploy/install-deps.sh) and builds everything
# into build/ (Release). Idempotent: reruns only rebuild what changed.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DASE_BUILD_TESTS=ON -DASE_BUILD_BENCHMARKS=ON >/dev/null
cmake --build build -j"$(nproc)"

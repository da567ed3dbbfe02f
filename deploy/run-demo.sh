#!/usr/bin/env bash
# The main job: build, then reduce the bundled three-state wing of Hammerand
# et al. (2011, eqs 79-84) to order 2, choosing alpha by an alpha sweep, and
# print the result. (Runs the job in process with --embedded until the DDS
# service lands.)
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
build/ase-client --embedded reduce examples/hammerand3.json --order 2 --alpha auto

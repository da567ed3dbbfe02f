#!/usr/bin/env bash
# The main job: build, start a real asered on a loopback-only DDS domain,
# reduce the bundled three-state wing of Hammerand et al. (2011, eqs 79-84)
# to order 2 through ase-client (alpha chosen by an alpha sweep), generate the
# Goland wing ASE model and find its flutter point and a reduced model through
# the same server, print the results, and stop the server (SIGTERM, clean
# shutdown).
set -euo pipefail
cd "$(dirname "$0")/.."
# Only the two programs it runs: the first result comes once they are built
# (the test command builds the tests and benchmarks).
bash deploy/build.sh asered ase-client
export FASTRTPS_DEFAULT_PROFILES_FILE="$PWD/deploy/fastdds-loopback.xml"
DOMAIN=${ASE_DEMO_DOMAIN:-77}
build/asered --domain "$DOMAIN" --id demo-server &
server=$!
trap '[ "$BASHPID" = "$$" ] && kill "$server" 2>/dev/null || true' EXIT
build/ase-client --domain "$DOMAIN" servers
build/ase-client --domain "$DOMAIN" reduce examples/hammerand3.json --order 2 --alpha auto
# An ASE model from its ingredients: the Goland wing (beam FE modes, Theodorsen
# strip aerodynamics, Roger RFA, flap on an actuator), its flutter point from
# the eigenvalues over a speed sweep, then a 10-state reduction of it.
build/ase-client generate goland -o build/goland.json
build/ase-client --domain "$DOMAIN" analyze build/goland.json --sweep V --from 60 --to 200 --points 15
build/ase-client --domain "$DOMAIN" reduce build/goland.json --order 10 --alpha auto
kill -TERM "$server"
wait "$server"
trap - EXIT

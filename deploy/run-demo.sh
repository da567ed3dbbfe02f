#!/usr/bin/env bash
# The main job: build, start a real asered on a loopback-only DDS domain,
# reduce the bundled three-state wing of Hammerand et al. (2011, eqs 79-84)
# to order 2 through ase-client (alpha chosen by an alpha sweep), print the
# result, and stop the server (SIGTERM, clean shutdown).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
export FASTRTPS_DEFAULT_PROFILES_FILE="$PWD/deploy/fastdds-loopback.xml"
DOMAIN=${ASE_DEMO_DOMAIN:-77}
build/asered --domain "$DOMAIN" --id demo-server &
server=$!
trap 'kill "$server" 2>/dev/null || true' EXIT
build/ase-client --domain "$DOMAIN" servers
build/ase-client --domain "$DOMAIN" reduce examples/hammerand3.json --order 2 --alpha auto
kill -TERM "$server"
wait "$server"
trap - EXIT

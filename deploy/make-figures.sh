#!/usr/bin/env bash
# Regenerates the example figures of docs/user-guide.md (docs/figures/*.png) from real
# jobs: each job runs on a server in this process (--embedded, loopback
# profile) and its figure is drawn by `ase-client plot` (gnuplot).
# Usage: deploy/make-figures.sh [BUILD_DIR]   (after deploy/build.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
client="$build/ase-client"
out=docs/figures
tmp=$(mktemp -d)
trap '[ "$BASHPID" = "$$" ] && rm -rf "$tmp"' EXIT  # not in a forked child (see tests/service/restart_stress.py)
export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$PWD/deploy/fastdds-loopback.xml}
mkdir -p "$out"
"$client" generate goland -o "$tmp/goland.json" > /dev/null
"$client" generate goland --modes 5 --lags 2 --form nasa -o "$tmp/plant.json" > /dev/null
# The Goland wing reduced from 20 to 10 states; [H]'s three-state wing swept
# over alpha; the Goland wing's flutter point; 4th-order control laws ([N]).
"$client" --embedded --json reduce "$tmp/goland.json" --order 10 > "$tmp/reduce.json"
"$client" --embedded --json sweep examples/hammerand3.json --points 11 > "$tmp/sweep.json"
"$client" --embedded --json analyze "$tmp/goland.json" --sweep V --from 60 --to 200 --points 15 > "$tmp/analyze.json"
"$client" --embedded --json synthesize "$tmp/plant.json" --order 4 --ru 0,1e-5 > "$tmp/synthesize.json"
# A 15-point speed study of the Goland wing at order 10 (the aligned family);
# an analyze study over three Mach models (the strip generator with the
# Prandtl-Glauert factor) with the order-10 family's flutter point per Mach.
"$client" --embedded --json study "$tmp/goland.json" --speeds 60:200:15 --order 10 > "$tmp/study.json"
"$client" generate goland --mach 0.5 -o "$tmp/goland-m05.json" > /dev/null
"$client" generate goland --mach 0.7 -o "$tmp/goland-m07.json" > /dev/null
"$client" --embedded --json study "$tmp/goland.json" --speeds 60:200:15 --do analyze \
  --mach-models "$tmp/goland-m05.json,$tmp/goland-m07.json" --mach 0,0.5,0.7 --order 10 > "$tmp/study-analyze.json"
for kind in reduce sweep analyze synthesize study study-analyze; do
  "$client" plot "$tmp/$kind.json" -o "$out/$kind.png"
done

#!/usr/bin/env bash
# Command 1 of the README: installs what is missing, builds, and runs the main job on
# embedded defaults. Until the server exists (issue 8) the main job is the demo
# session: simulated with the embedded defaults, checked against the session format,
# and reconstructed (planar tracking, compounding) into demo/reconstruction.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${SKINMAP_BUILD_DIR:-$root/build}
demo=${SKINMAP_DEMO_DIR:-$root/demo}

bash "$root/deploy/install-deps.sh"
bash "$root/deploy/build.sh" "$build"

skinmap="$build/tools/skinmap/skinmap"
rm -rf "$demo/session"
mkdir -p "$demo"
"$skinmap" simulate --out "$demo/session" --seed 1 --preview "$demo/preview.png"
"$skinmap" validate "$demo/session"
"$skinmap" reconstruct "$demo/session" --out "$demo/reconstruction" --method planar
echo "demo session: $demo/session (contact sheet: $demo/preview.png)"
echo "reconstruction: $demo/reconstruction (poses.json, report.json, volume.mha)"

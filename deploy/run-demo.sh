#!/usr/bin/env bash
# Command 1 of the README: installs what is missing, builds, and runs the main job on
# embedded defaults: a demo patient's first visit is simulated, checked against the
# session format and reconstructed with skin SLAM (poses, skin map, compounded volume)
# into demo/reconstruction; a second visit is then relocalized in that skin map into
# demo/relocalization. `skinmap serve --data demo/platform` runs the platform itself.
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
"$skinmap" reconstruct "$demo/session" --out "$demo/reconstruction"
rm -rf "$demo/second-visit"
"$skinmap" simulate --out "$demo/second-visit" --seed 1 --visit 2
"$skinmap" relocalize --map "$demo/reconstruction" --session "$demo/second-visit" --out "$demo/relocalization"
echo "demo session: $demo/session (contact sheet: $demo/preview.png)"
echo "reconstruction: $demo/reconstruction (poses.json, report.json, volume.mha, skin_map.bin)"
echo "second visit relocalized in the first visit's map: $demo/relocalization (poses.json, report.json)"
echo "the platform: $skinmap serve --data $demo/platform (a clinic token: $skinmap clinic add NAME --data $demo/platform)"

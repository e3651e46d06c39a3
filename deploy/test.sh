#!/usr/bin/env bash
# Command 2 of the README (and all of .ci/run): installs what is missing, builds, and
# runs the whole test suite with ctest, ending in ctest's summary line.
# Real data is read from ../shared beside the checkout (or $SKINMAP_SHARED_DIR); tests
# that need it skip with a message when it is absent.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${SKINMAP_BUILD_DIR:-$root/build}

bash "$root/deploy/install-deps.sh"
bash "$root/deploy/build.sh" "$build"
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 600

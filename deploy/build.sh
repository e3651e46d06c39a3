#!/usr/bin/env bash
# Configures and builds SkinMap in Release (with ccache when installed).
# Usage: deploy/build.sh [BUILD_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$(nproc)"
# The browser client (web/): npm ci only when the lockfile changed since the last install,
# then a Vite build into web/dist, which `skinmap serve` serves at /. Skipped without npm.
if command -v npm >/dev/null 2>&1; then
  web=$root/web
  if [ ! -f "$web/node_modules/.package-lock.json" ] || [ "$web/package-lock.json" -nt "$web/node_modules/.package-lock.json" ]; then
    (cd "$web" && npm ci --no-audit --no-fund)
  fi
  (cd "$web" && npm run --silent build -- --logLevel warn)
else
  echo "build: npm not found; the browser client (web/) is not built" >&2
fi

#!/usr/bin/env bash
# Installs the Debian 12 packages SkinMap builds and tests with. Idempotent: packages
# already present are left alone, and apt-get runs only when something is missing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libopencv-dev libeigen3-dev libceres-dev
  libboost-dev libboost-system-dev libboost-filesystem-dev
  libsqlite3-dev libssl-dev libyaml-dev libvtk9-dev
  nlohmann-json3-dev libcli11-dev libarchive-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  chromium chromium-driver firefox-esr xvfb   # browser tests of web/ (tests/web)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "deploy: all ${#packages[@]} packages already installed"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "deploy: missing packages (${missing[*]}); run this script as root to install them" >&2
  exit 1
fi

echo "deploy: installing ${#missing[@]} missing packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"

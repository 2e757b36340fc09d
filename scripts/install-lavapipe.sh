#!/usr/bin/env bash
# Installs lavapipe, Vulkan's software rasterizer (Debian package mesa-vulkan-drivers), so that
# wgpu has a real adapter on a machine without a GPU. On Debian 12 (bookworm) it takes Mesa 25.0
# from bookworm-backports: its lavapipe ran `hevx bench --backend gpu --designs 256 --cycles udds`
# faster than bookworm's own Mesa 22.3 here in 32 of 36 runs in turn, median 1.057 (README, "GPU
# sweep"), compiles the table kernel in 5.8 s instead of 33.8 s, and runs shader loops out.
# Elsewhere, or where backports cannot be reached, the distribution's own. Needs root (apt-get).
#
#   scripts/install-lavapipe.sh          # then: target/release/hevx adapters
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

installed() { dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true; }
have=$(installed)
if [ -n "$have" ] && [ "${have%%.*}" -ge 25 ] 2>/dev/null; then
  echo "lavapipe: mesa-vulkan-drivers $have (already installed)"
  exit 0
fi

codename=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")
if [ "$codename" = bookworm ]; then
  list=/etc/apt/sources.list.d/hevx-bookworm-backports.list
  [ -f "$list" ] || echo "deb http://deb.debian.org/debian bookworm-backports main" >"$list"
  if apt-get update -qq && apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers libvulkan1 >/dev/null; then
    echo "lavapipe: mesa-vulkan-drivers $(installed) (bookworm-backports)"
    exit 0
  fi
  echo "lavapipe: bookworm-backports could not be installed from; taking bookworm's own Mesa" >&2
  rm -f "$list"
fi
if [ -z "$have" ]; then
  apt-get update -qq
  apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi
echo "lavapipe: mesa-vulkan-drivers $(installed)"

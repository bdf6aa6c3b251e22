#!/usr/bin/env bash
# Installs the Debian packages stablegrasp needs (only those missing), then configures and builds.
# Idempotent and quick when everything is present. Usage: scripts/setup.sh [build-dir]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$here/build}

packages=(
  cmake ninja-build ccache g++ pkg-config
  libeigen3-dev libassimp-dev libqhull-dev libglpk-dev
  nlohmann-json3-dev libcli11-dev zlib1g-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-calib3d-dev
  libembree-dev libapriltag-dev libpcl-dev libbullet-dev
  libgtest-dev libbenchmark-dev
  slurmctld slurmd slurm-client munge chromium
  clang libclang-rt-14-dev
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [[ $(id -u) -ne 0 ]] && sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$here" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
echo "setup: building in $build"
cmake --build "$build" --parallel "$(nproc)"

#!/usr/bin/env bash
# Install every Debian package rodpile needs (idempotent), then configure and build.
# Usage: scripts/setup.sh [BUILD_DIR] [extra cmake args...]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$here/build}"
shift || true

pkgs=(build-essential cmake ninja-build git pkg-config libgtest-dev libbenchmark-dev libomp-dev zlib1g-dev
      libtomlplusplus-dev nlohmann-json3-dev python3 python3-matplotlib python3-numpy python3-vtk9 python3-ase
      ffmpeg lammps ccache parallel slurmctld slurmd slurm-client munge
      pybind11-dev python3-pybind11 python3-dev python3-pytest)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing: ${missing[*]}"
  if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq || true
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build" -j "$(nproc)"

#!/usr/bin/env bash
# Installs the Debian 12 packages mskstab needs, only those that are missing.
set -euo pipefail
pkgs=(g++ cmake ninja-build pkg-config
      libeigen3-dev libboost-dev libnlopt-cxx-dev coinor-libipopt-dev
      libgtest-dev libbenchmark-dev libtomlplusplus-dev nlohmann-json3-dev
      libcli11-dev libfmt-dev python3-matplotlib
      pybind11-dev python3-dev python3-numpy python3-pandas python3-pytest
      python3-setuptools python3-wheel python3-pip python3-venv jupyter-nbconvert python3-ipykernel
      libopenmpi-dev openmpi-bin
      libpugixml-dev libmujoco-dev
      clang-format-14 clang-tidy-14)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

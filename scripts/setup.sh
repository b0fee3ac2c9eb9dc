#!/usr/bin/env bash
# Installs every build and test dependency from Debian's packages when missing.
# Run as root on Debian 12 (or with sudo available).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libnanoflann-dev libcli11-dev libspdlog-dev libfmt-dev
  nlohmann-json3-dev libtbb-dev libpng-dev libjpeg62-turbo-dev zlib1g-dev libzstd-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang clang-format libclang-rt-14-dev
  libtorch-dev
  # OpenBLAS (OpenMP build, sharing libtorch's thread pool) replaces the reference
  # BLAS behind libblas.so.3: libtorch's matrix products run ~15x faster.
  libopenblas0-openmp
  libopencv-dev
  # The Python module (python/): built for and tested with Debian's /usr/bin/python3.
  python3-dev python3-numpy python3-pybind11 python3-pytest python3-torch
  chromium
  # The Slurm test (scripts/slurm/slurm_test.sh) starts its own one-node cluster.
  slurm-wlm munge
)
if [[ -n "${POSECOMPASS_EXTRA_PACKAGES:-}" ]]; then
  read -r -a extra <<<"${POSECOMPASS_EXTRA_PACKAGES}"
  packages+=("${extra[@]}")
fi

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"

#!/usr/bin/env bash
# Installs every Debian package the project needs. Safe to re-run: it only
# installs what is missing. Must run as root (or through sudo).
set -euo pipefail

# libdnnl-dev is oneDNN, which generation uses for its packed weights; its
# CMake package asks for OpenCL (Debian builds it with the GPU runtime), which
# is only a recommendation of the package: hence ocl-icd-opencl-dev.
packages=(
  build-essential cmake ninja-build pkg-config
  libtorch-dev libopenblas0-openmp libdnnl-dev ocl-icd-opencl-dev
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
  libglm-dev libassimp-dev assimp-testmodels
  libgtest-dev libgmock-dev
  nlohmann-json3-dev libcli11-dev libxxhash-dev
  clang libclang-rt-14-dev
  wordnet-base
  blender
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "[install-deps] installing: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The reference BLAS makes every matmul about 30x slower: make sure the
# OpenMP OpenBLAS is the selected libblas.so.3.
blas=$(ls /usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3 2>/dev/null || true)
if [ -n "$blas" ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO update-alternatives --set libblas.so.3-x86_64-linux-gnu "$blas" >/dev/null 2>&1 || true
  lapack=/usr/lib/x86_64-linux-gnu/openblas-openmp/liblapack.so.3
  [ -e "$lapack" ] && $SUDO update-alternatives --set liblapack.so.3-x86_64-linux-gnu "$lapack" >/dev/null 2>&1 || true
fi
echo "[install-deps] ok"

#!/usr/bin/env bash
# Configures and builds everything into build/ (the CLI lands in build/bin/umf).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${UMF_JOBS:-$(nproc)}
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$jobs"

#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test: GoogleTest suites,
# the CLI end to end, and the tests inside real headless Blender (via ctest);
# then a short fuzz pass over every reader of untrusted files (scripts/fuzz.sh:
# 20,000 inputs per target from a fixed seed, under ASan and UBSan).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
cd build
ctest --output-on-failure -j "${UMF_JOBS:-2}"
cd ..
bash scripts/fuzz.sh --runs 20000

#!/usr/bin/env bash
# Installs dependencies, builds, and runs every test through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
export POSECOMPASS_NO_PROGRESS=1
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900

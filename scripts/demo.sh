#!/usr/bin/env bash
# Installs dependencies, builds, and runs the self-contained demo into demo_out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
./build/posecompass demo --out demo_out "$@"

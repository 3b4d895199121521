#!/usr/bin/env bash
# Build into build/ and run every test (install missing packages first).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
manitrack_ensure_packages
manitrack_build "$@"
ctest --test-dir "$MANITRACK_BUILD_DIR" --output-on-failure -j "${MANITRACK_JOBS:-2}"

#!/usr/bin/env bash
# The main job from a fresh machine: install missing packages, build into build/, run.
# Until the tracker's apps are wired in here, the main job lists the plugins found.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
manitrack_ensure_packages
manitrack_build "$@"
"$MANITRACK_BUILD_DIR/bin/manitrack-plugins"

#!/usr/bin/env bash
# Regenerates the shipped drive recordings (scenarios/drives/*.rlxr) from their specs.
#   scripts/make_drives.sh [BUILD_DIR]   (default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
cmake --build "$build" --target roadlux >/dev/null
for spec in scenarios/drives/*.json; do
  "$build/bin/roadlux" scenario drive "$spec" -o "${spec%.json}.rlxr"
done

#!/usr/bin/env bash
# The two commands of the README:
#   ./run.sh demo [roadlux demo options]   set up, build if needed, drive the demo into out/demo/
#   ./run.sh test                          set up, build, run the whole test suite
# Anything else is passed to the roadlux executable after set-up and build:
#   ./run.sh serve --headless ...
set -euo pipefail
cd "$(dirname "$0")"

scripts/setup.sh

preset=default
dir=build
if [ "${CI:-}" = "true" ]; then  # same build, warnings as errors, its own directory
  preset=ci
  dir=build-ci
fi
if [ ! -f "$dir/CMakeCache.txt" ] || [ "$preset" = ci ]; then
  cmake --preset "$preset" >/dev/null
fi
cmake --build "$dir" --parallel "$(nproc)"

cmd="${1:-demo}"
shift || true
case "$cmd" in
  test)
    exec ctest --test-dir "$dir" --output-on-failure --parallel "$(nproc)" "$@"
    ;;
  *)
    exec "$dir/bin/roadlux" "$cmd" "$@"
    ;;
esac

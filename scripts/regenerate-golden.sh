#!/usr/bin/env bash
# Rewrites tests/golden/*.png (display) and *.exr (cd/m2) from the current renderer. Look at
# each image before committing: the HDR comparison is what catches a change of physics.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --build build --target roadlux_gl_tests
ROADLUX_UPDATE_GOLDEN=1 ./build/bin/roadlux_gl_tests --gtest_filter='Frames/GoldenGLTest.*'
ls -l tests/golden/

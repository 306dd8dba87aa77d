#!/usr/bin/env bash
# Installs every Debian package roadlux needs to build, test and run the demo.
# Does nothing when they are all present. Needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config
  libglfw3-dev libglm-dev libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri libepoxy-dev
  libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler
  libopenimageio-dev openimageio-tools libgeographiclib-dev libeigen3-dev
  libembree-dev libtbb-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev libzstd-dev
  libgtest-dev libgmock-dev libbenchmark-dev python3-matplotlib python3-numpy python3-venv fonts-dejavu-core xvfb xauth
  clang-16 libclang-rt-16-dev  # libFuzzer: the fuzz preset and CI's fuzz stage (scripts/fuzz.sh)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# HDR-FLIP for `roadlux bench btf-render` (flip-evaluator from PyPI, in .venv-flip beside the
# build, with Debian's numpy). Only the bench needs it: without a package index this warns and
# goes on, and the bench says FLIP is left out.
flip_venv() {
  local here venv
  here="$(cd "$(dirname "$0")/.." && pwd)"
  venv="$here/.venv-flip"
  if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c "import flip_evaluator" 2>/dev/null; then return 0; fi
  if ! /usr/bin/python3 -m venv --system-site-packages "$venv" >/dev/null 2>&1 ||
     ! "$venv/bin/pip" install -q --disable-pip-version-check flip-evaluator==1.7 >/dev/null 2>&1; then
    echo "roadlux setup: could not install flip-evaluator in $venv (no package index?); bench btf-render leaves HDR-FLIP out" >&2
  fi
  return 0
}

if [ ${#missing[@]} -eq 0 ]; then
  flip_venv
  exit 0
fi

echo "roadlux setup: installing ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then sudo="sudo"; else
    echo "roadlux setup: not root and no sudo; install as root: apt-get install ${missing[*]}" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
flip_venv

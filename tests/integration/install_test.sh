#!/usr/bin/env bash
# An installed roadlux works with the source and build trees out of reach: install into a
# temporary prefix, move the prefix elsewhere (so that no path known at build time is right),
# and assess the installed lamp set with plots. Usage: install_test.sh BUILD_DIR
set -euo pipefail
build=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
mv "$tmp/prefix" "$tmp/moved"
cd "$tmp"
"$tmp/moved/bin/roadlux" lamp assess "$tmp/moved/share/roadlux/lamps/lampset-a.json" --report "$tmp/report"
for f in report.json report.md isolux.png screen.png; do
  test -s "$tmp/report/$f" || { echo "missing $f" >&2; exit 1; }
done
echo "installed roadlux works from $tmp/moved"

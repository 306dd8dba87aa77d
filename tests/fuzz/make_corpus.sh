#!/usr/bin/env bash
# Regenerates tests/fuzz/corpus/: envelopes and photometry from tests/fuzz/make_seeds.cpp, the
# rest with the roadlux CLI (small BTFs, raw and zstd, and their compressed forms) and the
# shipped scenes and lamp sets. Usage: tests/fuzz/make_corpus.sh [BUILD_DIR]   (default build)
set -euo pipefail
cd "$(dirname "$0")/../.."
build="${1:-build}"
cmake --build "$build" --target roadlux roadlux_fuzz_seeds >/dev/null
out=tests/fuzz/corpus
rm -rf "$out"
"$build/bin/roadlux_fuzz_seeds" "$out"
mkdir -p "$out/btf" "$out/btfc" "$out/scene" "$out/lamp_set"  # rlxr: from make_seeds
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
rlx="$build/bin/roadlux"
"$rlx" btf synth --material asphalt-dry --size 2 --sampling regular:2,4,60 --spp 1 --float --no-zstd -o "$tmp/dry.btf" >/dev/null
"$rlx" btf synth --material asphalt-wet --size 3 --sampling regular:2,3,70 --spp 1 -o "$tmp/wet.btf" >/dev/null
# With its water layer stored raw, so that the fuzz target can fix its checksum.
"$rlx" btf synth --material asphalt-wet --size 3 --sampling regular:2,3,70 --spp 1 --no-zstd -o "$tmp/wet-raw.btf" >/dev/null
# The fuzz target reads its first byte as the mode: 1 fixes the checksums, 0 does not.
for f in dry wet wet-raw; do
  { printf '\001'; cat "$tmp/$f.btf"; } > "$out/btf/$f-fixcrc"
  { printf '\000'; cat "$tmp/$f.btf"; } > "$out/btf/$f"
done
"$rlx" btf compress "$tmp/dry.btf" --method cmf --clusters 2 -o "$out/btfc/dry-cmf.btfc" >/dev/null
"$rlx" btf compress "$tmp/wet.btf" --method pca --components 2 -o "$out/btfc/wet-pca.btfc" >/dev/null
"$rlx" btf compress "$tmp/wet.btf" --method lpca --clusters 2 --components 1 -o "$out/btfc/wet-lpca.btfc" >/dev/null
cp scenarios/scenes/*.json "$out/scene/"
# OSI: the first byte is the message type for the target (0 SensorView, 1 GroundTruth).
mkdir -p "$out/osi" "$out/esmini"
for f in tests/data/osi/*_sv_*.osi; do { printf '\000'; cat "$f"; } > "$out/osi/$(basename "$f" .osi)"; done
for f in tests/data/osi/*_gt_*.osi; do { printf '\001'; cat "$f"; } > "$out/osi/$(basename "$f" .osi)"; done
cp tests/data/esmini/*.csv "$out/esmini/"
cp headlamps/lamps/lampset-*.json "$out/lamp_set/"
# Inputs that once crashed a target stay in its corpus, so every fuzz run replays them first.
for d in tests/fuzz/regressions/*/; do cp "$d"* "$out/$(basename "$d")/"; done
echo "corpus in $out:"
for d in "$out"/*/; do echo "  $(basename "$d"): $(ls "$d" | wc -l) files, $(du -sh "$d" | cut -f1)"; done

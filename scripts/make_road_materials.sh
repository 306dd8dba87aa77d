#!/usr/bin/env bash
# Makes the shipped BTF road materials (visual_server/materials/*.btfc) with roadlux itself:
# a virtual acquisition (btf synth) of each material, compressed with the seed paper's cmf (and
# each also with PCA, which the shipped scene draws factored: BTF_FACTORED, BTF_WET_FACTORED), and a provenance file that records the commands, the sizes and each file's
# error against a converged acquisition (btf eval --reference). About 10 minutes on 2 cores
# (11 min 46 s on 2026-12-14).
#   scripts/make_road_materials.sh [BUILD_DIR]      (default: build)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
roadlux="${1:-$here/build}/bin/roadlux"
out="$here/visual_server/materials"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
[ -x "$roadlux" ] || { echo "make_road_materials: $roadlux not built (cmake --build build)" >&2; exit 1; }

# name material size spp methods: asphalt 4 cm tiles at 128 texels (0.31 mm a texel), marking
# paint 1 cm at 64 (0.16 mm); spp 4 (against the spp 16 reference: see the provenance file).
# Each method of one acquisition: cmf:K writes NAME.btfc, pca:C writes NAME-pca.btfc.
materials=(
  "asphalt-dry asphalt-dry 128 4 cmf:64 pca:4"
  "asphalt-wet asphalt-wet 128 4 cmf:64 pca:4"
  "marking-paint marking-paint 64 4 cmf:64 pca:4"
)
prov="$out/PROVENANCE.md"
tmp_prov="$work/PROVENANCE.md"
{
  echo "# Shipped BTF road materials"
  echo
  echo "Made by \`scripts/make_road_materials.sh\` with $("$roadlux" --version 2>/dev/null || echo '(version unknown)') on $(date -u +%Y-%m-%d)."
  echo "Each is a \`btf synth\` acquisition (UBO2003 sampling, 81 x 81 directions) compressed with"
  echo "\`btf compress --method cmf\` (and with \`--method pca\` too: the shipped scene's road and markings, drawn factored);"
  echo "its error is against the same material at spp 16 (\`btf eval --reference\`)."
  echo
  echo "| file | command | bytes | ratio | rel_rmse vs spp 16 | noise floor (rel) |"
  echo "| --- | --- | --- | --- | --- | --- |"
} > "$tmp_prov"
for m in "${materials[@]}"; do
  read -r name material size spp methods <<< "$m"
  echo "== $name: synth ${size}x${size} spp $spp, reference spp 16, $methods" >&2
  "$roadlux" btf synth --material "$material" --size "$size" --sampling ubo2003 --spp "$spp" --seed 1 --quiet -o "$work/$name.btf"
  "$roadlux" btf synth --material "$material" --size "$size" --sampling ubo2003 --spp 16 --seed 1 --quiet -o "$work/$name-ref.btf"
  for spec in $methods; do
    method="${spec%%:*}"
    param="${spec#*:}"
    case "$method" in
      cmf) file="$name.btfc"; args=(--method cmf --clusters "$param") ;;
      pca) file="$name-pca.btfc"; args=(--method pca --components "$param") ;;
      *) echo "make_road_materials: unknown method $spec" >&2; exit 1 ;;
    esac
    "$roadlux" btf compress "$work/$name.btf" "${args[@]}" --quiet -o "$work/$file"
    "$roadlux" btf eval "$work/$name.btf" "$work/$file" --reference "$work/$name-ref.btf" --report "$work/$file-eval" --no-plots >&2
    row=$(/usr/bin/env python3 - "$work/$file-eval/report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["results"][0]
print(f'{r["bytes"]} | {r["ratio_8bit"]:.0f}:1 | {r["rel_rmse"]:.3f} | {r.get("rel_noise_floor", -1):.3f}')
PY
)
    echo "| \`$file\` | \`btf synth --material $material --size $size --spp $spp --seed 1\`, \`btf compress ${args[*]}\` | $row |" >> "$tmp_prov"
    mv "$work/$file" "$out/$file.tmp" && mv "$out/$file.tmp" "$out/$file"
  done
  rm -f "$work/$name.btf" "$work/$name-ref.btf"
done
mv "$tmp_prov" "$prov"
echo "make_road_materials: wrote $out" >&2

#!/usr/bin/env bash
# Times the crafted inputs of the reliability issue (issue 13): each regression test that feeds
# them runs alone, and the table gives its time (gtest's) and its peak memory above that of
# the same binary running a trivial test (so the cost of the case, not of loading the binary).
# Target: every case answered with a clear error in under 100 ms and under 100 MB.
#   scripts/crafted_cases.sh [BUILD_DIR]   (default build)
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-build}/bin/roadlux_unit_tests"
cases=(
  "ValidateTest.HugeTrafficFindsEveryRepeatedIdWithABoundedMessage|1 MiB state, 177 485 pose-less vehicles"
  "SceneTest.NumbersOutOfRangeAreErrorsNotAborts|scene with 1e999 and wrong types"
  "SceneTest.AHugeRoadIsRefusedBeforeItIsBuilt|scene of 40 x 100 km with 0.1 m dashes"
  "LampSetTest.CraftedSetsAreErrorsNotAborts|lamp set with 1e999"
  "BtfSynthTest.CraftedMaterialFilesAreErrorsNotAborts|material file with 1e999"
  "BtfFileTest.CraftedSizesAreRefusedBeforeAnythingIsAllocated|.btf: 1e10 width, 5000 directions, 4.2 GB chunk, wrap"
  "BtfCompressTest.CraftedBtfcHeadersAreRefusedNotCrashed|.btfc: empty shape, 1e10 width, offset 2^64, 2^90 bytes"
  "IesReaderTest.TiltIncludeAndTiltFile|IES TILT=<path>"
  "ReadFileTest.FifosDevicesAndFoldersAreRefusedWithoutBlocking|FIFO, device, folder as input"
)
rss_of() { /usr/bin/time -f "%M" "$bin" --gtest_filter="$1" 2>&1 >/dev/null | tail -1; }
base=$(rss_of "PoseTest.*")
printf '%-62s %8s %10s  %s\n' case ms "extra MB" test
for c in "${cases[@]}"; do
  name="${c%%|*}" what="${c#*|}"
  out=$(/usr/bin/time -f "RSS %M" "$bin" --gtest_filter="$name" 2>&1)
  if ! grep -q "\[  PASSED  \] 1 test" <<<"$out"; then echo "$name FAILED:"; echo "$out" | tail -20; exit 1; fi
  ms=$(grep -o "\[       OK \] $name ([0-9]* ms)" <<<"$out" | grep -o "([0-9]*" | tr -d '(')
  rss=$(grep -o "RSS [0-9]*" <<<"$out" | grep -o "[0-9]*")
  printf '%-62s %8s %10.1f  %s\n' "$what" "$ms" "$(echo "($rss - $base) / 1024" | bc -l)" "$name"
done
echo "(baseline: the binary running PoseTest.* peaks at $((base / 1024)) MB)"

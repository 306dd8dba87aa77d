#!/usr/bin/env bash
# The replay pacing benchmark of issue 12: a 60 Hz drive of S seconds (default 60) is recorded
# from a server's tap, then replayed in real time into a second server; replay reports how
# late each state left against its schedule (p50, p99, max; target p99 <= 1 ms).
#   scripts/replay_pacing.sh [SECONDS] [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
rlx="${2:-build}/bin/roadlux"
tmp="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
"$rlx" serve --headless --size 160x120 --fps 0 --quiet --state-bind tcp://127.0.0.1:* --control tcp://127.0.0.1:* \
  --tap tcp://127.0.0.1:* --endpoints-file "$tmp/a.json" &
"$rlx" serve --headless --size 160x120 --fps 0 --quiet --state-bind tcp://127.0.0.1:* --control tcp://127.0.0.1:* \
  --endpoints-file "$tmp/b.json" &
for f in a b; do for _ in $(seq 100); do [ -s "$tmp/$f.json" ] && break; sleep 0.1; done; done
get() { /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }
"$rlx" record --connect "$(get "$tmp/a.json" tap)" -o "$tmp/drive.rlxr" --duration $((secs + 3)) --quiet &
rec=$!
sleep 1
"$rlx" send --connect "$(get "$tmp/a.json" state)" --seq 1 --count $((secs * 60)) --rate 60 --pose 0,-1.75,0 >/dev/null
wait $rec
"$rlx" scenario info "$tmp/drive.rlxr"
"$rlx" replay "$tmp/drive.rlxr" --connect "$(get "$tmp/b.json" state)" --control "$(get "$tmp/b.json" control)" --quiet \
  --pacing-json "$tmp/pacing.json"
cat "$tmp/pacing.json"

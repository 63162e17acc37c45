#!/usr/bin/env bash
# bench/anim.sh: an animation as one job against one job per frame.
#
#   bench/anim.sh [RUNS] [FRAMES]   (default 3 runs, all 360 frames; medians)
#
# On ../shared/scenes/anim_camera_around_david (800x800 frames, a 100k-triangle
# mesh placed twice), the wall time of:
#   sequence   one `tessera render -j 2` of the FRAMES frame files
#   separate   FRAMES invocations of `tessera render -j 2`, one frame each
#   farm       one `tessera coordinator` job with two `tessera worker -j 1`
# and the per-frame ratio separate / sequence (the work frames share: parsed
# meshes and their BVHs, reused by content). Frames are checked byte-identical
# between the three.
set -eu
RUNS=${1:-3}
FRAMES=${2:-360}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
SHARED=${SHARED:-$root/../shared}
make -s -C "$root" all >&2
T=$root/bin/tessera
src=$SHARED/scenes/anim_camera_around_david
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT
mapfile -t frames < <(find "$src" -maxdepth 1 -name 'davids_camera_*.xml' | sort | head -n "$FRAMES")
ms() { echo $(( ($(date +%s%N) - $1) / 1000000 )); }
# below the ephemeral range: a worker connecting before the coordinator binds could
# otherwise, rarely, connect its socket to itself and take the port (tests/procs.sh)
port=$((20000 + RANDOM % 10000))
for run in $(seq 1 "$RUNS"); do
    rm -rf "$work"/seq "$work"/sep "$work"/farm
    t0=$(date +%s%N); "$T" render -q -j 2 -o "$work/seq" "${frames[@]}"; tq=$(ms "$t0")
    t0=$(date +%s%N)
    for f in "${frames[@]}"; do "$T" render -q -j 2 -o "$work/sep" "$f"; done
    ts=$(ms "$t0")
    ep=tcp://127.0.0.1:$port
    "$T" worker --connect "$ep" -j 1 2>/dev/null & w1=$!
    "$T" worker --connect "$ep" -j 1 2>/dev/null & w2=$!
    pids=("$w1" "$w2")
    sleep 0.3
    t0=$(date +%s%N); "$T" coordinator --bind "$ep" -q -o "$work/farm" "${frames[@]}"; tf=$(ms "$t0")
    kill "$w1" "$w2"; wait "$w1" "$w2" 2>/dev/null || true
    pids=()
    port=$((port + 1))
    echo "$tq $ts $tf" >> "$work/raw.txt"
    for d in seq sep farm; do # every frame present, so the comparison below is not vacuous
        n=$(find "$work/$d" -maxdepth 1 -name '*.png' | wc -l)
        [ "$n" -eq "${#frames[@]}" ] || { echo "MISSING: $d has $n of ${#frames[@]} frames"; exit 1; }
    done
    for p in "$work"/seq/*.png; do
        b=$(basename "$p")
        cmp -s "$p" "$work/sep/$b" && cmp -s "$p" "$work/farm/$b" || { echo "DIFFERENT: $b"; exit 1; }
    done
done
python3 - "$work/raw.txt" "${#frames[@]}" "$RUNS" <<'PY'
import sys, statistics as st
rows = [[float(x) for x in l.split()] for l in open(sys.argv[1])]
n = int(sys.argv[2])
q, s, f = (st.median(r[i] for r in rows) for i in range(3))
print(f'| {n} frames of anim_camera_around_david, 800x800 | wall (s) | per frame (s) | frames/s |')
print('|---|---|---|---|')
print(f'| one `tessera render -j 2` of the sequence | {q/1e3:.2f} | {q/1e3/n:.3f} | {n/(q/1e3):.2f} |')
print(f'| {n} separate `tessera render -j 2` | {s/1e3:.2f} | {s/1e3/n:.3f} | {n/(s/1e3):.2f} |')
print(f'| coordinator + two `tessera worker -j 1` (TCP) | {f/1e3:.2f} | {f/1e3/n:.3f} | {n/(f/1e3):.2f} |')
print(f'\nseparate / sequence per frame: {s/q:.2f}x  (medians of {sys.argv[3]} runs; frames byte-identical)')
PY

#!/usr/bin/env bash
# bench/scenes.sh: times of every renderable HW1/HW2 scene of ../shared.
#
#   bench/scenes.sh [RUNS] [THREADS]     (default 5 runs, all cores)
#
# For each scene whose files are all present, runs `tessera render --stats`
# RUNS times (alternating scenes between runs, so a burst of load on this
# shared machine does not hit one scene only) and prints a markdown table of
# the medians: parse, build (BVHs), render, total (their sum) and wall (the
# whole process: start-up, PNG encoding included), plus rays/s. The race
# against the fastest correct course tracers, side by side, is
# ../shared/peers/race.sh.
set -eu
RUNS=${1:-5}
THREADS=${2:-$(nproc)}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
SHARED=${SHARED:-$root/../shared}
BIN=$root/bin/tessera
make -s -C "$root" >&2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mapfile -t scenes < <(find "$SHARED/scenes/hw1/inputs" "$SHARED/scenes/hw2/inputs" -name '*.xml' | sort)
ok=()
for s in "${scenes[@]}"; do
    if "$BIN" render -q -o "$work/probe" "$s" 2>/dev/null; then ok+=("$s"); fi
done
for run in $(seq 1 "$RUNS"); do
    for s in "${ok[@]}"; do
        t0=$(date +%s%N)
        "$BIN" render -q -j "$THREADS" -o "$work/out" --stats "$work/st.json" "$s"
        t1=$(date +%s%N)
        python3 - "$work/st.json" "$s" "$(( (t1 - t0) / 1000 ))" "$SHARED/scenes/" >> "$work/raw.txt" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))['scenes'][0]
name = sys.argv[2].replace(sys.argv[4], '')
print(name, d['parse_ms'], d['build_ms'], d['render_ms'], int(sys.argv[3]) / 1000.0,
      d['triangles'], d['rays']['total'])
EOF
    done
done
python3 - "$work/raw.txt" "$RUNS" "$THREADS" <<'EOF'
import sys, statistics as st, collections
rows = collections.defaultdict(list)
for line in open(sys.argv[1]):
    f = line.split()
    rows[f[0]].append([float(x) for x in f[1:]])
print(f'| scene | triangles | parse ms | build ms | render ms | total ms | wall s | Mrays/s |')
print('|---|---|---|---|---|---|---|---|')
for name in sorted(rows):
    r = rows[name]
    med = lambda i: st.median(x[i] for x in r)
    parse, build, render, wall = med(0), med(1), med(2), med(3)
    tris, rays = r[0][4], r[0][5]
    print(f'| {name} | {int(tris)} | {parse:.1f} | {build:.1f} | {render:.1f} | {parse + build + render:.1f} '
          f'| {wall / 1000:.3f} | {rays / render / 1000:.1f} |')
print(f'\n(medians of {sys.argv[2]} runs, {sys.argv[3]} threads)')
EOF

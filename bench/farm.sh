#!/usr/bin/env bash
# bench/farm.sh: what the messaging costs, on this machine.
#
#   bench/farm.sh [RUNS]        (default 5; medians)
#
# For every renderable HW2 scene of ../shared, the wall time of:
#   plain   bench/plain -j 2: the render-tile function from two plain threads,
#           no ZeroMQ (the baseline of a plain multi-threaded renderer); plain and
#           render alternate at going first from one run to the next
#   render  tessera render -j 2 (coordinator + in-process worker over inproc://)
#   farm    tessera coordinator over TCP loopback with two `tessera worker -j 1`
#           (fresh worker processes per run, started first, so nothing is cached;
#           --min-workers 2, so the job starts on both: idle workers retry every
#           25 ms each at its own phase, and the second would join up to 25 ms late)
# and the throughput ratios render/plain (target >= 0.97) and farm/render
# (target >= 0.95), per scene within that job and with every scene as a job
# of its own (scenes that render in under SHORT_MS, default 200 ms, SHORT_REPS
# times a run, default 4, for more samples where the noise weighs most). Then
# the dispatch capacity: 8x8 tiles of a 4K frame with one sphere (129,600
# tiles) through render and through the farm, in tiles/s (target >= 20,000),
# and in leases/s (such cheap tiles go out in spans of several,
# coordinator/coordinator.h). Images are checked byte-identical across all
# three.
set -eu
RUNS=${1:-5}
SHORT_MS=${SHORT_MS:-200}
SHORT_REPS=${SHORT_REPS:-4}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
SHARED=${SHARED:-$root/../shared}
make -s -C "$root" all bench >&2
T=$root/bin/tessera
P=$root/build/release/bench/plain
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT
# below the ephemeral range: a worker connecting before the coordinator binds could
# otherwise, rarely, connect its socket to itself and take the port (tests/procs.sh)
port=$((20000 + RANDOM % 10000))

ms() { echo $(( ($(date +%s%N) - $1) / 1000000 )); }

farm_run() { # out scene... : coordinator + 2 fresh workers, prints wall ms
    local out=$1; shift
    local ep=tcp://127.0.0.1:$port
    "$T" worker --connect "$ep" -j 1 --name b1 2>/dev/null & local w1=$!
    "$T" worker --connect "$ep" -j 1 --name b2 2>/dev/null & local w2=$!
    pids=("$w1" "$w2")
    sleep 0.3
    local t0; t0=$(date +%s%N)
    "$T" coordinator --bind "$ep" --min-workers 2 -q -o "$out" "$@"
    local t; t=$(ms "$t0")
    kill "$w1" "$w2"; wait "$w1" "$w2" 2>/dev/null || true
    pids=()
    port=$((port + 1))
    echo "$t"
}

scenes=()
for s in $(find "$SHARED/scenes/hw2/inputs" -name '*.xml' | sort); do
    "$T" render -q -o "$work/probe" "$s" 2>/dev/null && scenes+=("$s")
done
raw=$work/raw.txt
mkdir -p "$work/plain" "$work/render" "$work/farm"
for run in $(seq 1 "$RUNS"); do
    # the whole scene set as one job: throughput, start-up paid once. plain and
    # render take turns at going first: whichever follows the previous run's farm
    # processes is slower (plain measured 1.56 s back to back with render, 1.62-1.66 s
    # when it always went first)
    run_plain() { t0=$(date +%s%N); "$P" -j 2 --tile 64 -o "$work/plain" "${scenes[@]}" > "$work/plain.txt"; tp=$(ms "$t0"); }
    run_render() { t0=$(date +%s%N); "$T" render -q -j 2 -o "$work/render" --stats "$work/rs.json" "${scenes[@]}"; tr=$(ms "$t0"); }
    if [ $((run % 2)) -eq 1 ]; then run_plain; run_render; else run_render; run_plain; fi
    tf=$(farm_run "$work/farm" --stats "$work/fs.json" "${scenes[@]}")
    echo "ALL $tp $tr $tf" >> "$raw"
    # per scene: render time (first tile out to last image written), from --stats
    python3 - "$work/plain.txt" "$work/rs.json" "$work/fs.json" "$SHARED/scenes/" >> "$raw" <<'PY'
import json, sys
plain = {l.split()[1][5:]: float(l.split()[2][8:]) for l in open(sys.argv[1])}
r = {s['file']: s for s in json.load(open(sys.argv[2]))['scenes']}
f = {s['file']: s for s in json.load(open(sys.argv[3]))['scenes']}
for k in r:
    print(k.replace(sys.argv[4], ''), plain[k], r[k]['render_ms'], f[k]['render_ms'])
PY
    t0=$(date +%s%N); "$T" render -q -j 2 --tile 8 -o "$work/render" --stats "$work/ds.json" "$here/data/sphere_4k.xml"; dr=$(ms "$t0")
    df=$(farm_run "$work/farm" --tile 8 --stats "$work/dfs.json" "$here/data/sphere_4k.xml")
    leases=$(python3 -c 'import json, sys
print(*(json.load(open(p))["farm"]["leases"] for p in sys.argv[1:]))' "$work/ds.json" "$work/dfs.json")
    echo "dispatch $dr $df $leases" >> "$work/dispatch.txt"
    # and every scene as a job of its own (no neighbour's load or tail overlaps it),
    # scenes under SHORT_MS SHORT_REPS times a run: the shorter the scene, the larger
    # this machine's noise against it
    for s in "${scenes[@]}"; do
        reps=1
        for rep in $(seq 1 "$SHORT_REPS"); do
            [ "$rep" -le "$reps" ] || break
            "$T" render -q -j 2 -o "$work/alone_r" --stats "$work/as.json" "$s"
            farm_run "$work/alone_f" --stats "$work/afs.json" "$s" > /dev/null
            python3 - "$work/as.json" "$work/afs.json" "$SHARED/scenes/" >> "$work/alone.txt" <<'PY'
import json, sys
r, f = (json.load(open(p))['scenes'][0] for p in sys.argv[1:3])
print(r['file'].replace(sys.argv[3], ''), r['render_ms'], f['render_ms'])
PY
            reps=$(python3 -c 'import json, sys
print(int(sys.argv[3]) if json.load(open(sys.argv[1]))["scenes"][0]["render_ms"] < float(sys.argv[2]) else 1)' \
                "$work/as.json" "$SHORT_MS" "$SHORT_REPS")
        done
    done
done
for f in "$work"/alone_r/*.png; do
    cmp -s "$f" "$work/alone_f/$(basename "$f")" || { echo "DIFFERENT: alone farm $(basename "$f")"; exit 1; }
done
for f in "$work"/plain/*.png; do
    b=$(basename "$f")
    cmp -s "$f" "$work/render/$b" || { echo "DIFFERENT: render $b"; exit 1; }
    cmp -s "$f" "$work/farm/$b" || { echo "DIFFERENT: farm $b"; exit 1; }
done
cmp -s "$work/render/sphere_4k.png" "$work/farm/sphere_4k.png" || { echo "DIFFERENT: sphere_4k"; exit 1; }
python3 - "$raw" "$work/dispatch.txt" "$RUNS" "$work/alone.txt" <<'PY'
import sys, statistics as st, collections
rows = collections.defaultdict(list)
for line in open(sys.argv[1]):
    f = line.split(); rows[f[0]].append([float(x) for x in f[1:]])
a = rows.pop('ALL')
p, r, f = (st.median(x[i] for x in a) for i in range(3))
print('Whole job (every renderable HW2 scene in one invocation, wall time):\n')
print('| plain -j 2 (s) | render -j 2 (s) | farm, 2 workers x -j 1 (s) | render / plain | farm / render |')
print('|---|---|---|---|---|')
print(f'| {p/1e3:.3f} | {r/1e3:.3f} | {f/1e3:.3f} | {p/r:.3f} | {r/f:.3f} |')
print('\nPer scene, within that job (plain: whole scene incl. parse and build; render and farm:')
print('first tile out to last image written, from --stats):\n')
print('| scene | plain (s) | render (s) | farm (s) | farm / render |')
print('|---|---|---|---|---|')
for n in sorted(rows):
    p, r, f = (st.median(x[i] for x in rows[n]) for i in range(3))
    print(f'| {n} | {p/1e3:.3f} | {r/1e3:.3f} | {f/1e3:.3f} | {r/f:.3f} |')
alone = collections.defaultdict(list)
for line in open(sys.argv[4]):
    f = line.split(); alone[f[0]].append((float(f[1]), float(f[2])))
print('\nEach scene as a job of its own (first tile out to image written, from --stats;')
print('render and farm alternate, so "paired" is the median of each pair\'s ratio):\n')
print('| scene | runs | render (s) | farm (s) | farm / render | paired |')
print('|---|---|---|---|---|---|')
for n in sorted(alone):
    r, f = (st.median(x[i] for x in alone[n]) for i in range(2))
    paired = st.median(x[0] / x[1] for x in alone[n])
    print(f'| {n} | {len(alone[n])} | {r/1e3:.3f} | {f/1e3:.3f} | {r/f:.3f} | {paired:.3f} |')
d = [[float(x) for x in l.split()[1:]] for l in open(sys.argv[2])]
tiles = 480 * 270
dr, df, lr, lf = (st.median(x[i] for x in d) for i in range(4))
print(f'\nDispatch, 8x8 tiles of a 3840x2160 one-sphere frame ({tiles} tiles, whole command wall time):')
print(f'render (inproc): {dr/1e3:.3f} s = {tiles/(dr/1e3):,.0f} tiles/s; '
      f'farm (TCP, 2 workers): {df/1e3:.3f} s = {tiles/(df/1e3):,.0f} tiles/s')
print(f'leases (one TILE and one RESULT each; cheap tiles go in spans of several): render '
      f'{lr:,.0f} = {lr/(dr/1e3):,.0f} leases/s, farm {lf:,.0f} = {lf/(df/1e3):,.0f} leases/s')
print(f'(medians of {sys.argv[3]} runs; images byte-identical across plain, render and farm)')
PY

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
# times a run, default 4, for more samples where the noise weighs most; render
# and farm alternate at going first). A single image of a short scene measures
# mostly latency (the scene's fetch and load, the last tiles' tail), so each
# scene's throughput is measured too: copies of it as one job (each copy names
# its images apart, so its content hash differs and every copy is fetched,
# parsed and built afresh, in both modes), as many as make THRU_MS (default
# 1000 ms) of rendering, at most 16, in images per second over the job's
# render_ms (--stats: first tile out to last image written), THRU_PAIRS
# (default 2) render/farm pairs a run, alternating who goes first. Then
# the dispatch capacity: 8x8 tiles of a 4K frame with one sphere (129,600
# tiles) through render and through the farm, in tiles/s (target >= 20,000),
# and in leases/s (such cheap tiles go out in spans of several,
# coordinator/coordinator.h). Images are checked byte-identical across all
# three.
set -eu
RUNS=${1:-5}
SHORT_MS=${SHORT_MS:-200}
SHORT_REPS=${SHORT_REPS:-4}
THRU_MS=${THRU_MS:-1000}
THRU_PAIRS=${THRU_PAIRS:-2}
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
copies=()
for s in $(find "$SHARED/scenes/hw2/inputs" -name '*.xml' | sort); do
    "$T" render -q -o "$work/probe" --stats "$work/probe.json" "$s" 2>/dev/null || continue
    scenes+=("$s")
    # the copies of it for the throughput runs, next to links to its folder's
    # files (its PLY paths are relative to it)
    k=$(python3 -c 'import json, math, sys
ms = json.load(open(sys.argv[1]))["scenes"][0]["render_ms"]
print(max(1, min(16, math.ceil(float(sys.argv[2]) / max(ms, 1)))))' "$work/probe.json" "$THRU_MS")
    c=$work/copies/$(basename "$s" .xml)
    mkdir -p "$c"
    for f in "$(dirname "$s")"/*; do [ "${f%.xml}" != "$f" ] || ln -s "$f" "$c/"; done
    list=
    for i in $(seq 1 "$k"); do
        sed "s#<ImageName>\([^<]*\)\.png</ImageName>#<ImageName>\1_copy$i.png</ImageName>#" "$s" > "$c/copy$i.xml"
        list="$list $c/copy$i.xml"
    done
    copies+=("$list")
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
            alone_r() { "$T" render -q -j 2 -o "$work/alone_r" --stats "$work/as.json" "$s"; }
            alone_f() { farm_run "$work/alone_f" --stats "$work/afs.json" "$s" > /dev/null; }
            if [ $(((run + rep) % 2)) -eq 0 ]; then alone_r; alone_f; else alone_f; alone_r; fi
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
    # each scene's throughput: its copies as one job
    for i in "${!scenes[@]}"; do
        for pair in $(seq 1 "$THRU_PAIRS"); do
            # shellcheck disable=SC2086 # the list of copies, split on purpose
            thru_r() { "$T" render -q -j 2 -o "$work/thru_r" --stats "$work/ts.json" ${copies[$i]}; }
            # shellcheck disable=SC2086
            thru_f() { farm_run "$work/thru_f" --stats "$work/tfs.json" ${copies[$i]} > /dev/null; }
            if [ $(((run + pair) % 2)) -eq 0 ]; then thru_r; thru_f; else thru_f; thru_r; fi
            python3 - "$work/ts.json" "$work/tfs.json" "${scenes[$i]#"$SHARED/scenes/"}" >> "$work/thru.txt" <<'PY'
import json, sys
r, f = (json.load(open(p)) for p in sys.argv[1:3])
print(sys.argv[3], len(r['scenes']), r['farm']['render_ms'], f['farm']['render_ms'])
PY
        done
    done
done
for f in "$work"/thru_r/*.png; do
    cmp -s "$f" "$work/thru_f/$(basename "$f")" || { echo "DIFFERENT: throughput farm $(basename "$f")"; exit 1; }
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
python3 - "$raw" "$work/dispatch.txt" "$RUNS" "$work/alone.txt" "$work/thru.txt" <<'PY'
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
thru = collections.defaultdict(list)
for line in open(sys.argv[5]):
    f = line.split(); thru[f[0]].append((int(f[1]), float(f[2]), float(f[3])))
print('\nEach scene\'s throughput: copies of it as one job, each copy fetched, parsed and built')
print('afresh (images/s over the job\'s first tile out to last image written, from --stats;')
print('render and farm alternate at going first, "paired" is the median of the pairs\' ratios):\n')
print('| scene | copies | pairs | render (images/s) | farm (images/s) | farm / render | paired |')
print('|---|---|---|---|---|---|---|')
for n in sorted(thru):
    k = thru[n][0][0]
    r, f = (st.median(x[i] for x in thru[n]) for i in (1, 2))
    paired = st.median(x[1] / x[2] for x in thru[n])
    print(f'| {n} | {k} | {len(thru[n])} | {k/(r/1e3):.2f} | {k/(f/1e3):.2f} | {r/f:.3f} | {paired:.3f} |')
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

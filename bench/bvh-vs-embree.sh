#!/usr/bin/env bash
# bench/bvh-vs-embree.sh: Tessera's BVH (bench/bvh) against Embree 3
# (../shared/tools/embree-bench, RTC_BUILD_QUALITY_MEDIUM, single-ray
# kernels), run alternately on the same machine, same rays, same meshes.
#
#   bench/bvh-vs-embree.sh [RUNS]        (default 5 runs of each, medians)
#
# Meshes: ../shared/meshes/bunny.ply, dragon_200k.ply and its 800k Loop
# subdivision (made with embree-bench's mesh-subdiv). Embree is installed from
# Debian (libembree-dev) by this script, for benchmarking only: Tessera itself
# never links it. Prints a table of medians and the Tessera/Embree ratios for
# throughput (higher is better) and build time (lower is better), and checks
# that the hit counts agree to within 0.01%.
# Env: SHARED (../shared), WORK (/tmp/tessera-bvh-bench), THREADS (1,2), RES (800x800).
set -eu
RUNS=${1:-5}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
SHARED=${SHARED:-$root/../shared}
WORK=${WORK:-/tmp/tessera-bvh-bench}
THREADS=${THREADS:-1,2}
RES=${RES:-800x800}
mkdir -p "$WORK"

if ! [ -f /usr/include/embree3/rtcore.h ]; then
    echo "installing libembree-dev (benchmark only)" >&2
    if [ "$(id -u)" = 0 ]; then apt-get install -y libembree-dev >&2; else sudo apt-get install -y libembree-dev >&2; fi
fi
make -s -C "$SHARED/tools/embree-bench" OUT="$WORK/embree" >&2
make -s -C "$root" bench >&2
TB="$root/build/release/bench/bvh"
EB="$WORK/embree/embree-bench"

meshes=("$SHARED/meshes/bunny.ply" "$SHARED/meshes/dragon_200k.ply")
big="$WORK/dragon_800k.ply"
if ! [ -f "$big" ]; then
    "$WORK/embree/mesh-subdiv" "$SHARED/meshes/dragon_200k.ply" "$big" 1 >&2
fi
meshes+=("$big")

raw="$WORK/results.txt"
: > "$raw"
for run in $(seq 1 "$RUNS"); do
    for m in "${meshes[@]}"; do
        echo "run $run/$RUNS $(basename "$m")" >&2
        "$TB" "$m" --res "$RES" --threads "$THREADS" --passes 5 --build-reps 3 \
            | sed -n 's/^RESULT /RESULT impl=tessera /p' >> "$raw"
        "$EB" "$m" --res "$RES" --threads "$THREADS" --passes 5 --build-reps 3 \
            --quality medium --kernels i1,o1,d1 \
            | sed -n 's/^RESULT /RESULT impl=embree /p' >> "$raw"
    done
done

python3 - "$raw" <<'EOF'
import sys, statistics as st, collections
rows = []
for line in open(sys.argv[1]):
    kv = dict(f.split('=', 1) for f in line.split()[1:] if '=' in f)
    rows.append(kv)
kmap = {'i1': 'primary', 'o1': 'shadow', 'd1': 'diffuse'}
vals = collections.defaultdict(list)   # (impl, mesh, threads, what) -> values
counts = {}
for r in rows:
    impl, mesh, thr = r['impl'], r['mesh'], r['threads']
    if 'build_ms' in r:
        vals[(impl, mesh, thr, 'build_ms')].append(float(r['build_ms']))
        if 'bytes_per_tri' in r:
            vals[(impl, mesh, thr, 'bytes_per_tri')].append(float(r['bytes_per_tri']))
        if 'bvh_mb' in r:
            vals[(impl, mesh, thr, 'bytes_per_tri')].append(float(r['bvh_mb']) * 1048576 / int(r['tris']))
    if 'kernel' in r:
        k = kmap.get(r['kernel'], r['kernel'])
        vals[(impl, mesh, thr, k)].append(float(r['mrays']))
        counts[(impl, mesh, thr, k)] = int(r['count'])
meshes = sorted({k[1] for k in vals}, key=lambda m: ['bunny.ply', 'dragon_200k.ply', 'dragon_800k.ply'].index(m) if m in ['bunny.ply', 'dragon_200k.ply', 'dragon_800k.ply'] else 9)
threads = sorted({k[2] for k in vals})
med = lambda k: st.median(vals[k]) if vals.get(k) else float('nan')
print('| mesh | threads | figure | Tessera | Embree | Tessera/Embree |')
print('|---|---|---|---|---|---|')
bad = False
for m in meshes:
    for t in threads:
        for what in ['build_ms', 'bytes_per_tri', 'primary', 'shadow', 'diffuse']:
            a, b = med(('tessera', m, t, what)), med(('embree', m, t, what))
            unit = {'build_ms': 'ms', 'bytes_per_tri': 'B/tri'}.get(what, 'Mrays/s')
            print(f'| {m} | {t} | {what} ({unit}) | {a:.2f} | {b:.2f} | {a / b:.2f} |')
            if what in ('primary', 'shadow', 'diffuse'):
                ca, cb = counts.get(('tessera', m, t, what)), counts.get(('embree', m, t, what))
                if ca is not None and cb is not None and abs(ca - cb) > 1e-4 * max(cb, 1):
                    print(f'COUNT MISMATCH {m} threads={t} {what}: tessera {ca} embree {cb}')
                    bad = True
print(f'(medians of {len(vals[("tessera", meshes[0], threads[0], "primary")])} runs; counts agree to 0.01%: {"NO" if bad else "yes"})')
sys.exit(1 if bad else 0)
EOF

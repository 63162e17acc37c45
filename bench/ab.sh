#!/usr/bin/env bash
# bench/ab.sh: two builds of Tessera side by side, on the same machine, in one run.
#
#   bench/ab.sh A_ROOT B_ROOT [RUNS] [SCENE_FILTER...]   (default 5 runs; medians)
#
# A_ROOT and B_ROOT are checkouts with their binaries built (`make && make bench`),
# e.g. a worktree of the last release and this tree. For every renderable HW1/HW2 scene
# of ../shared (or those whose path contains one of SCENE_FILTER), the wall time of
# `tessera render -q -j 2` from A and from B, alternating which goes first from one run
# to the next; then `bench/bvh` of each on ../shared/meshes/bunny.ply and
# dragon_200k.ply (primary, shadow and diffuse Mrays/s, one thread). Prints medians and
# B/A (wall: below 1 is faster; rays: above 1 is faster), and checks that A and B wrote
# the same bytes for every image.
# Env: SHARED (../shared), WORK (a temporary folder), BVH=0 to skip bench/bvh.
set -u
A=$(cd "${1:?usage: bench/ab.sh A_ROOT B_ROOT [RUNS] [SCENE_FILTER...]}" && pwd)
B=$(cd "${2:?usage: bench/ab.sh A_ROOT B_ROOT [RUNS] [SCENE_FILTER...]}" && pwd)
RUNS=${3:-5}
shift 2
[ $# -gt 0 ] && shift
here=$(cd "$(dirname "$0")" && pwd)
SHARED=${SHARED:-$here/../../shared}
if ! [ -d "$SHARED/scenes" ]; then
    echo "bench/ab.sh: no ../shared/scenes here (set SHARED)" >&2
    exit 2
fi
SHARED=$(cd "$SHARED" && pwd)
for r in "$A" "$B"; do
    [ -x "$r/bin/tessera" ] || { echo "bench/ab.sh: $r/bin/tessera is not built" >&2; exit 2; }
done
WORK=${WORK:-$(mktemp -d)}
trap 'rm -rf "$WORK"' EXIT
now() { date +%s%N; }
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }

# the scenes: every XML whose PLY files are all there
scenes=()
while IFS= read -r f; do
    if [ $# -gt 0 ]; then
        hit=0
        for s in "$@"; do [[ $f == *"$s"* ]] && hit=1; done
        [ $hit = 1 ] || continue
    fi
    d=$(dirname "$f") ok=1
    while IFS= read -r p; do
        [ -f "$d/$p" ] || ok=0
    done < <(grep -o 'plyFile="[^"]*"' "$f" | sed 's/plyFile="\(.*\)"/\1/')
    [ $ok = 1 ] && scenes+=("$f")
done < <(find "$SHARED/scenes/hw1" "$SHARED/scenes/hw2" -name '*.xml' | sort)

printf '%-52s %9s %9s %7s %s\n' scene A_s B_s B/A bytes
same_all=1
for f in "${scenes[@]}"; do
    name=${f#"$SHARED/scenes/"}
    : >"$WORK/a" && : >"$WORK/b"
    for i in $(seq "$RUNS"); do
        order="A B"
        [ $((i % 2)) = 0 ] && order="B A"
        for who in $order; do
            root=$A
            [ "$who" = B ] && root=$B
            out="$WORK/out_$who"
            rm -rf "$out"
            t0=$(now)
            "$root/bin/tessera" render -q -j 2 -o "$out" "$f" >/dev/null 2>&1
            t1=$(now)
            echo $(((t1 - t0) / 1000)) >>"$WORK/$(echo "$who" | tr AB ab)"
        done
    done
    same=yes
    for p in "$WORK"/out_A/*.png; do
        [ -f "$p" ] || continue
        cmp -s "$p" "$WORK/out_B/$(basename "$p")" || same=DIFFER
    done
    [ "$same" = yes ] || same_all=0
    a=$(median <"$WORK/a") b=$(median <"$WORK/b")
    awk -v s="$name" -v a="$a" -v b="$b" -v y="$same" \
        'BEGIN { printf "%-52s %9.3f %9.3f %7.3f %s\n", s, a / 1e6, b / 1e6, b / a, y }'
done

if [ "${BVH:-1}" != 0 ]; then
    for r in "$A" "$B"; do
        [ -x "$r/build/release/bench/bvh" ] || { echo "bench/ab.sh: $r: make bench first" >&2; exit 2; }
    done
    printf '\n%-18s %-8s %9s %9s %7s\n' mesh rays A B B/A
    for m in bunny dragon_200k; do
        : >"$WORK/bvh"
        for i in $(seq "$RUNS"); do
            order="A B"
            [ $((i % 2)) = 0 ] && order="B A"
            for who in $order; do
                root=$A
                [ "$who" = B ] && root=$B
                "$root/build/release/bench/bvh" "$SHARED/meshes/$m.ply" --res 800x800 --threads 1 \
                    --passes 3 --build-reps 1 | sed -n "s/^RESULT /$who /p" >>"$WORK/bvh"
            done
        done
        for k in primary shadow diffuse; do
            a=$(awk -v k="$k" '$1 == "A" && $0 ~ "kernel=" k " " { for (i = 2; i <= NF; i++) if ($i ~ /^mrays=/) print substr($i, 7) }' "$WORK/bvh" | median)
            b=$(awk -v k="$k" '$1 == "B" && $0 ~ "kernel=" k " " { for (i = 2; i <= NF; i++) if ($i ~ /^mrays=/) print substr($i, 7) }' "$WORK/bvh" | median)
            awk -v m="$m" -v k="$k" -v a="$a" -v b="$b" \
                'BEGIN { printf "%-18s %-8s %9.2f %9.2f %7.3f\n", m, k, a, b, (a > 0 ? b / a : 0) }'
        done
    done
fi
[ $same_all = 1 ] || { echo "bench/ab.sh: A and B wrote different bytes for some image" >&2; exit 1; }

#!/usr/bin/env bash
# bench/parse.sh [BIN] [RUNS]: the parse time of every scene in its XML and its JSON form.
#
# For every course scene of ../shared with a JSON twin, and every project scene
# (scenes/*.xml with the scenes/*.json that make builds), renders both forms RUNS times
# (default 7), alternating XML and JSON, with `tessera render -q -j 2 --stats`, and
# prints the medians of parse_ms (reading the file, building the scene, loading PLY
# files) and of total_ms per form, the ratio JSON/XML and the JSON parse time as a
# share of the scene's total. Scenes whose PLY files are missing are left out.
# Results belong in docs/BENCHMARKS.md.
set -u
BIN=${1:-bin/tessera}
RUNS=${2:-7}
SHARED=${TESSERA_SHARED:-../shared}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

pairs=()
if [ -d "$SHARED/scenes/hw1" ]; then
    while IFS= read -r j; do
        [ -f "${j%.json}.xml" ] && pairs+=("${j%.json}")
    done < <(find "$SHARED/scenes/hw1/inputs" "$SHARED/scenes/hw2/inputs" -name '*.json' | sort)
else
    echo "note: $SHARED/scenes is absent: project scenes only"
fi
for x in scenes/*.xml; do
    [ -f "${x%.xml}.json" ] && pairs+=("${x%.xml}")
done

# stat FILE KEY: a number of the first scene of a --stats file
stat() {
    python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["scenes"][0][sys.argv[2]])' "$1" "$2"
}
median() {
    sort -g | awk '{ v[NR] = $1 } END { if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}

printf '%-44s %9s %9s %6s %9s %8s\n' scene xml_ms json_ms ratio total_ms json_%
for p in "${pairs[@]}"; do
    name=${p#"$SHARED"/scenes/}
    ok=1
    : >"$tmp/xp" && : >"$tmp/jp" && : >"$tmp/jt"
    for ((r = 0; r < RUNS && ok; r++)); do
        for form in xml json; do
            if ! "$BIN" render -q -j 2 -o "$tmp/out" --stats "$tmp/s.json" "$p.$form" 2>/dev/null; then
                ok=0
                break
            fi
            if [ "$form" = xml ]; then
                stat "$tmp/s.json" parse_ms >>"$tmp/xp"
            else
                stat "$tmp/s.json" parse_ms >>"$tmp/jp"
                stat "$tmp/s.json" total_ms >>"$tmp/jt"
            fi
        done
        rm -rf "$tmp/out"
    done
    [ "$ok" = 1 ] || continue
    xm=$(median <"$tmp/xp") jm=$(median <"$tmp/jp") tm=$(median <"$tmp/jt")
    awk -v n="$name" -v x="$xm" -v j="$jm" -v t="$tm" \
        'BEGIN { printf "%-44s %9.2f %9.2f %6.2f %9.1f %7.1f%%\n", n, x, j, (x > 0 ? j / x : 0), t, (t > 0 ? 100 * j / t : 0) }'
done

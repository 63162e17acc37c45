#!/usr/bin/env bash
# tests/reference.sh BINDIR: renders every HW1/HW2 scene of ../shared and compares
# each image with its official reference (HW1: the closer of outputs/ and
# outputs_nobfc/); then renders every 2025 JSON twin and requires the PNG bytes of
# its XML. The bar per image: at least 99.5% of pixels within 2 levels
# on every channel, and a mean absolute error of at most 0.5 levels.
# Scenes whose PLY files are missing must fail with the clear missing-file
# error; the test checks the message names the path and the path is absent.
# Skips (exit 0, with a visible message) when ../shared is absent.
set -u
BIN=${1:-bin}
SHARED=${TESSERA_SHARED:-../shared}
MIN_WITHIN=99.5
MAX_MAE=0.5
if [ ! -d "$SHARED/scenes/hw1" ]; then
    echo "SKIP reference images: $SHARED/scenes is absent"
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
printf '%-52s %8s %9s %8s  %s\n' scene time_s within% mae result
for hw in hw1 hw2; do
    in="$SHARED/scenes/$hw/inputs"
    while IFS= read -r xml; do
        rel=${xml#"$in"/}
        reldir=$(dirname "$rel")
        out="$tmp/$hw/$rel.d"
        mkdir -p "$out"
        t0=$(date +%s.%N)
        "$BIN/tessera" render -q -o "$out" "$xml" 2> "$out/err.txt"
        rc=$?
        t1=$(date +%s.%N)
        secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
        if [ $rc -ne 0 ]; then
            msg=$(head -n 1 "$out/err.txt")
            missing=$(sed -n 's/.*cannot open \(.*\): No such file or directory.*/\1/p' "$out/err.txt" | head -n 1)
            if [ $rc -eq 2 ] && [ -n "$missing" ] && [ ! -e "$missing" ]; then
                printf '%-52s %8.2f %9s %8s  %s\n' "$hw/$rel" "$secs" - - "ok (missing file: ${missing#"$SHARED"/})"
            else
                printf '%-52s %8.2f %9s %8s  %s\n' "$hw/$rel" "$secs" - - "FAIL exit $rc: $msg"
                fail=1
            fi
            continue
        fi
        for png in "$out"/*.png; do
            name=$(basename "$png")
            best_w=-1 best_m=999 best_ref=
            for refdir in outputs outputs_nobfc; do
                ref="$SHARED/scenes/$hw/$refdir/$reldir/$name"
                [ -f "$ref" ] || continue
                line=$("$BIN/tessera-imgdiff" "$png" "$ref") || { echo "imgdiff failed: $line"; fail=1; continue; }
                w=$(echo "$line" | sed -n 's/.*within=\([0-9.]*\).*/\1/p')
                m=$(echo "$line" | sed -n 's/.*mae=\([0-9.]*\).*/\1/p')
                if awk -v m="$m" -v b="$best_m" 'BEGIN { exit !(m < b) }'; then
                    best_w=$w best_m=$m best_ref=$refdir
                fi
            done
            if [ -z "$best_ref" ]; then
                printf '%-52s %8.2f %9s %8s  %s\n' "$hw/$rel:$name" "$secs" - - "FAIL no reference image"
                fail=1
                continue
            fi
            verdict=ok
            if awk -v w="$best_w" -v m="$best_m" -v mw="$MIN_WITHIN" -v mm="$MAX_MAE" \
                'BEGIN { exit !(w < mw || m > mm) }'; then
                verdict=FAIL
                fail=1
            fi
            printf '%-52s %8.2f %9.3f %8.4f  %s\n' "$hw/$rel:$name" "$secs" "$best_w" "$best_m" "$verdict ($best_ref)"
        done
    done < <(find "$in" -name '*.xml' | sort)
done

# The 2025 JSON twins: each renders to the same PNG bytes as its XML (so the bar above
# holds for it too), or fails with the same exit status when the XML does.
echo "== JSON twins: the same images, byte for byte, as the XML beside them"
twins=0 same=0
for hw in hw1 hw2; do
    in="$SHARED/scenes/$hw/inputs"
    while IFS= read -r json; do
        xml=${json%.json}.xml
        rel=${json#"$in"/}
        [ -f "$xml" ] || { printf '%-52s %s\n' "$hw/$rel" "FAIL no XML twin"; fail=1; continue; }
        twins=$((twins + 1))
        xo="$tmp/twin/$hw/$rel.xml.d" jo="$tmp/twin/$hw/$rel.json.d"
        mkdir -p "$xo" "$jo"
        "$BIN/tessera" render -q -o "$xo" "$xml" 2>"$xo/err.txt"
        xrc=$?
        "$BIN/tessera" render -q -o "$jo" "$json" 2>"$jo/err.txt"
        jrc=$?
        why=""
        [ "$xrc" -eq "$jrc" ] || why+="exit $jrc, the XML's $xrc; "
        if [ "$jrc" -ne 0 ] && [ "$(wc -l <"$jo/err.txt")" -ne 1 ]; then why+="not one line on stderr; "; fi
        n=0
        for png in "$xo"/*.png; do
            [ -f "$png" ] || continue
            n=$((n + 1))
            cmp -s "$png" "$jo/$(basename "$png")" || why+="$(basename "$png") differs; "
        done
        extra=$(cd "$jo" && for f in *.png; do [ -f "$f" ] && [ ! -f "$xo/$f" ] && echo "$f"; done)
        [ -z "$extra" ] || why+="images the XML does not write: $extra; "
        if [ -n "$why" ]; then
            printf '%-52s %s\n' "$hw/$rel" "FAIL ${why%; }"
            fail=1
        else
            same=$((same + 1))
            printf '%-52s %s\n' "$hw/$rel" "ok ($n image(s) identical$([ "$jrc" -ne 0 ] && echo ", both exit $jrc: $(head -c 80 "$jo/err.txt")"))"
        fi
    done < <(find "$in" -name '*.json' | sort)
done
echo "JSON twins: $same of $twins as their XML"
[ "$twins" -gt 0 ] || { echo "FAIL no JSON twins found under $SHARED/scenes"; fail=1; }
if [ $fail -ne 0 ]; then
    echo "FAIL reference images: some scenes are below the bar ($MIN_WITHIN% within 2 levels, mae <= $MAX_MAE)"
    exit 1
fi
echo "ok reference images"

#!/usr/bin/env bash
# tests/e2e_json.sh: the course's 2025 JSON scene form, end to end, with the real binary.
#
#   1. The project's scenes in both forms (scenes/*.json are made by `make` with
#      tessera convert): each JSON renders to the PNG bytes of its XML; conversion is
#      stable (XML -> JSON -> XML -> JSON gives the same JSON text) for them and for
#      the XML scenes of tests/data; a scene without MaxRecursionDepth renders as
#      depth 6 in both forms.
#   2. tessera convert on the command line: both directions, standard output, a
#      folder, and its refusals (exit 2, one line, nothing written).
#   3. A folder holding frames in both forms renders each frame once (from its .json)
#      and says so; globs and lists of JSON files are frames like XML files; a
#      coordinator and two workers over TCP render JSON scenes (shipped by content
#      hash, PLY files included) to the same bytes.
#   4. A JSON animation (scenes/orbit.json: a <CameraPath> in JSON) stopped by SIGKILL
#      and run again with --resume ends byte-identical to an uninterrupted render; its
#      frames become a video with --video (ffmpeg; skipped without it).
#   5. ../shared: the course's XML frames of both david sequences, converted, equal the
#      course's JSON frames (as JSON values: 720 of 720); conversion is stable for every
#      HW scene file in either form; the 360 JSON frames of each sequence render as one
#      sequence byte-identical to the XML sequence with `tessera render`, and those of
#      camera_around_david also with a coordinator and two workers over TCP (under a
#      sanitizer build, every 24th frame). Skipped, visibly, without ../shared.
#
# Run from the repository root after make; TESSERA_BIN as for the other scripts,
# TESSERA_JSON_CASES (e.g. "1 3") to run only those cases, TESSERA_TEST_KEEP=1 to keep
# the logs. Prints one ok/FAIL line per case and a summary; exits 1 if any failed.
# shellcheck disable=SC2317  # functions reached through run_case "$fn"
set -u

BINDIR=${TESSERA_BINDIR:-bin}
BIN=${TESSERA_BIN:-$BINDIR/tessera}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_json: no tessera binary at '${TESSERA_BIN:-$BINDIR/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
if [ ! -f scenes/orbit.json ] || [ ! -f scenes/meshes/knot.ply ]; then
    echo "e2e_json: run me from the repository root after make (scenes/*.json, scenes/meshes)"
    exit 1
fi
ROOT=$PWD
SHARED=${TESSERA_SHARED:-../shared}
SCALE=1
SANITIZED=0
if grep -qa '__asan_init' "$BIN" 2>/dev/null; then
    SCALE=5
    SANITIZED=1
fi
T_JOB=$((120 * SCALE))
T_STOP=$((5 * SCALE))

PROCS_NAME=e2e_json
PROCS_CASES=${TESSERA_JSON_CASES:-}
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"

start_worker() {
    local name=$1
    shift
    start_proc "$name" "$BIN" worker --connect "$EP" --name "$name" "$@"
}

# run NAME ARGS...: tessera ARGS in the foreground, stdout and stderr into $CD/NAME.out,
# .err; RC its exit status.
run() {
    local name=$1
    shift
    "$BIN" "$@" >"$CD/$name.out" 2>"$CD/$name.err" </dev/null
    RC=$?
}

# farm_render OUTDIR SCENE...: a coordinator on $EP and two workers (-j 1, each with a
# cache of its own in $CD) render SCENE... into OUTDIR; the coordinator must exit 0.
farm_render() {
    local out=$1
    shift
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$out" -q "$@"
    local c=$SPID
    wait_listen "$((10 * SCALE))" || WHY+="the coordinator did not listen on $PORT; "
    start_worker w1 -j 1 --cache "$CD/cache1"
    start_worker w2 -j 1 --cache "$CD/cache2"
    coord_finish "$c" coord 0 "$T_JOB"
}

# want_rc NAME WANT: RC is WANT; a failing run says one line.
want_rc() {
    [ "$RC" = "$2" ] || WHY+="$1: exit $RC, expected $2 (stderr: $(oneline "$CD/$1.err")); "
    if [ "$2" != 0 ]; then
        local n
        n=$(wc -l <"$CD/$1.err")
        [ "$n" -eq 1 ] || WHY+="$1: $n lines on stderr, expected 1; "
    fi
}

# ---- 1. the project's scenes in both forms --------------------------------------
case_own_scenes() {
    local x j b n=0
    for x in scenes/*.xml; do
        b=$(basename "$x" .xml)
        j=scenes/$b.json
        [ -f "$j" ] || {
            WHY+="$j is missing (make builds it); "
            continue
        }
        run "x_$b" render -q -j 2 -o "$CD/x_$b" "$x"
        want_rc "x_$b" 0
        run "j_$b" render -q -j 2 -o "$CD/j_$b" "$j"
        want_rc "j_$b" 0
        check_same "$CD/j_$b" "$CD/x_$b"
        n=$((n + NSAME))
    done
    local f t
    for f in scenes/*.xml tests/data/ok_scene.xml tests/data/anim_path.xml; do
        t=$CD/conv_$(basename "$f" .xml)
        # (each also notes that the PLY files are not beside the copies: expected here)
        { "$BIN" convert "$f" "$t.1.json" && "$BIN" convert "$t.1.json" "$t.2.xml" &&
            "$BIN" convert "$t.2.xml" "$t.3.json"; } 2>>"$CD/conv.err" ||
            WHY+="convert failed on $f: $(oneline "$CD/conv.err"); "
        cmp -s "$t.1.json" "$t.3.json" || WHY+="$f: XML -> JSON -> XML -> JSON is not stable; "
        case $f in scenes/*)
            cmp -s "$t.1.json" "scenes/$(basename "$f" .xml).json" ||
                WHY+="scenes/$(basename "$f" .xml).json is not what convert makes now (make); "
            ;;
        esac
    done
    # MaxRecursionDepth absent is 6 in both forms: the same bytes as 6, not as 1
    local m=$CD/depth
    mkdir -p "$m"
    cp tests/data/ok_mirrors_default_depth.xml "$m/none.xml"
    "$BIN" convert "$m/none.xml" "$m/none.json" 2>>"$CD/conv.err"
    sed 's|<BackgroundColor>|<MaxRecursionDepth>6</MaxRecursionDepth><BackgroundColor>|' \
        "$m/none.xml" >"$m/six.xml"
    sed 's|<BackgroundColor>|<MaxRecursionDepth>1</MaxRecursionDepth><BackgroundColor>|' \
        "$m/none.xml" >"$m/one.xml"
    for f in none.xml none.json six.xml one.xml; do
        run "d_$f" render -q -j 2 -o "$m/$f.d" "$m/$f"
        want_rc "d_$f" 0
    done
    local png=mirrors_default_depth.png
    cmp -s "$m/none.xml.d/$png" "$m/six.xml.d/$png" || WHY+="no MaxRecursionDepth is not depth 6; "
    cmp -s "$m/none.json.d/$png" "$m/six.xml.d/$png" || WHY+="no MaxRecursionDepth in JSON is not depth 6; "
    cmp -s "$m/none.xml.d/$png" "$m/one.xml.d/$png" && WHY+="depth 1 renders as the default (the test scene shows nothing); "
    INFO="$n images identical in both forms; MaxRecursionDepth absent = 6 in both"
}

# ---- 2. tessera convert -----------------------------------------------------------
case_convert_cli() {
    local d=$CD
    run c1 convert tests/data/ok_scene.xml "$d/ok.json"
    want_rc c1 0
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert "Scene" in d' "$d/ok.json" ||
        WHY+="ok.json is not JSON with a Scene; "
    run c2 convert "$d/ok.json" "$d/ok.xml"
    want_rc c2 0
    grep -q '<Scene>' "$d/ok.xml" || WHY+="ok.xml has no <Scene>; "
    run c3 convert --to json tests/data/ok_scene.xml -
    want_rc c3 0
    cmp -s "$d/c3.out" "$d/ok.json" || WHY+="convert to - differs from convert to a file; "
    run c3b convert tests/data/ok_scene.xml - --to=json
    want_rc c3b 0
    # refusals: exit 2, one line, nothing written
    run r1 convert tests/data/ok_scene.xml -
    want_rc r1 2
    run r2 convert tests/data/ok_scene.xml "$d/ok.txt"
    want_rc r2 2
    [ ! -e "$d/ok.txt" ] || WHY+="ok.txt was written; "
    cp tests/data/ok_scene.xml "$d/same.xml"
    run r3 convert "$d/same.xml" "$d/same.xml"
    want_rc r3 2
    cmp -s "$d/same.xml" tests/data/ok_scene.xml || WHY+="same.xml was changed; "
    run r4 convert "$d/missing.xml" "$d/missing.json"
    want_rc r4 2
    printf '{"Scene": {\n  "Cameras": [1,\n' >"$d/trunc.json"
    run r5 convert "$d/trunc.json" "$d/trunc.xml"
    want_rc r5 2
    grep -q 'trunc.json:3: malformed JSON' "$d/r5.err" || WHY+="r5: $(oneline "$d/r5.err"); "
    run r6 convert --to yaml tests/data/ok_scene.xml "$d/x.json"
    want_rc r6 2
    run r7 convert tests/data/ok_scene.xml
    want_rc r7 2
    local left
    left=$(find "$d" -name '.*.tmp.*' | head -3)
    [ -z "$left" ] || WHY+="temporaries left: $left; "
    [ ! -e "$d/trunc.xml" ] && [ ! -e "$d/missing.json" ] && [ ! -e "$d/x.json" ] ||
        WHY+="a refused conversion wrote its output; "
    # a folder: every scene file in the other form, the PLY files it cannot reach said once
    mkdir -p "$d/in"
    cp scenes/quick.xml scenes/orbit.xml tests/data/ok_scene.xml "$d/in/"
    echo "notes" >"$d/in/readme.txt"
    run f1 convert "$d/in" "$d/outdir"
    want_rc f1 0
    [ "$(find "$d/outdir" -name '*.json' | wc -l)" -eq 3 ] ||
        WHY+="the folder gave $(find "$d/outdir" -name '*.json' | wc -l) JSON files, not 3; "
    grep -q 'name PLY files not found' "$d/f1.err" && [ "$(wc -l <"$d/f1.err")" -eq 1 ] ||
        WHY+="f1: no single note on the unreachable PLY files: $(oneline "$d/f1.err"); "
    # back to XML beside the meshes: renders as the original
    mkdir -p "$d/back"
    ln -s "$ROOT/scenes/meshes" "$d/back/meshes"
    run f2 convert --to xml "$d/outdir" "$d/back"
    want_rc f2 0
    run b1 render -q -j 2 -o "$d/back_img" "$d/back/quick.xml"
    want_rc b1 0
    run b2 render -q -j 2 -o "$d/orig_img" scenes/quick.xml
    check_same "$d/back_img" "$d/orig_img"
}

# ---- 3. frames in both forms, globs, lists ----------------------------------------
case_both_forms() {
    local d=$CD k
    mkdir -p "$d/frames" "$d/xmlonly"
    ln -s "$ROOT/scenes/meshes" "$d/frames/meshes"
    ln -s "$ROOT/scenes/meshes" "$d/xmlonly/meshes"
    for k in 0 1 2; do
        sed -e "s|<ImageName>quick.png</ImageName>|<ImageName>f_$k.png</ImageName>|" \
            -e "s|<ImageResolution>320 240</ImageResolution>|<ImageResolution>$((96 + 16 * k)) 72</ImageResolution>|" \
            scenes/quick.xml >"$d/xmlonly/f_$k.xml"
        cp "$d/xmlonly/f_$k.xml" "$d/frames/"
        "$BIN" convert "$d/xmlonly/f_$k.xml" "$d/frames/f_$k.json" 2>>"$d/conv.err" ||
            WHY+="convert f_$k: $(oneline "$d/conv.err"); "
    done
    run ref render -q -j 2 -o "$d/ref" "$d/xmlonly"
    want_rc ref 0
    run both render -q -j 2 -o "$d/both" "$d/frames"
    want_rc both 0
    check_same "$d/both" "$d/ref"
    grep -q '3 scenes are in a directory as both .xml and .json: rendering the .json' "$d/both.err" ||
        WHY+="no word on the frames in both forms: $(oneline "$d/both.err"); "
    run glob render -q -j 2 -o "$d/glob" "$d/frames/f_*.json"
    want_rc glob 0
    check_same "$d/glob" "$d/ref"
    run list render -q -j 2 -o "$d/list" "$d/frames/f_2.json" "$d/frames/f_0.json" "$d/frames/f_1.json"
    want_rc list 0
    check_same "$d/list" "$d/ref"
    # the farm: JSON scenes and their PLY files shipped by content hash to two workers
    farm_render "$d/farm" "$d/frames" scenes/orbit.json
    run orbit render -q -j 2 -o "$d/orbit" scenes/orbit.json
    cp "$d/ref"/*.png "$d/orbit/"
    check_same "$d/farm" "$d/orbit"
    INFO="farm of two workers: $NSAME images identical"
}

# ---- 4. a JSON animation: --resume and --video --------------------------------------
case_resume_video() {
    local d=$CD
    run ref render -q -j 2 -o "$d/ref" scenes/orbit.json
    want_rc ref 0
    local nref
    nref=$(find "$d/ref" -name '*.png' | wc -l)
    [ "$nref" -ge 24 ] || WHY+="orbit.json gave $nref images; "
    # -j 1, stopped (SIGSTOP) the moment its third frame is on disk, then killed: what it
    # wrote is what a crash leaves
    start_proc killed "$BIN" render -q -j 1 -o "$d/out" scenes/orbit.json
    local p=$SPID deadline=$(($(now_ms) + T_JOB * 1000))
    while alive "$p" && [ "$(now_ms)" -lt "$deadline" ] &&
        [ "$(find "$d/out" -maxdepth 1 -name '*.png' 2>/dev/null | wc -l)" -lt 3 ]; do
        sleep 0.01
    done
    kill -STOP "$p" 2>/dev/null
    kill_hard "$p"
    local before
    before=$(find "$d/out" -name '*.png' | wc -l)
    [ "$before" -lt "$nref" ] || WHY+="(setup) the render ended before it was killed; "
    run resume render -q -j 2 --resume -o "$d/out" scenes/orbit.json
    want_rc resume 0
    check_same "$d/out" "$d/ref"
    INFO="killed after $before of $nref frames; resumed: $NSAME identical"
    if ! command -v ffprobe >/dev/null 2>&1; then
        echo "note: 4: --video skipped: no ffmpeg/ffprobe on PATH"
        return
    fi
    run video render -q -j 2 -o "$d/vid" --video "$d/orbit.mp4" --fps 12 scenes/orbit.json
    want_rc video 0
    local frames
    frames=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames \
        -of csv=p=0 "$d/orbit.mp4" 2>/dev/null)
    [ "$frames" = "$nref" ] || WHY+="the video has '$frames' frames, expected $nref; "
    INFO+="; video: $frames frames"
}

# ---- 5. ../shared: the david sequences ---------------------------------------------
case_david() {
    local cam=$SHARED/scenes/anim_camera_around_david light=$SHARED/scenes/anim_light_around_david
    if [ ! -f "$cam/json/davids_camera_000.json" ] || [ ! -d "$cam/david_ply" ]; then
        echo "note: 5: skipped: $SHARED/scenes/anim_camera_around_david/json is absent"
        INFO="skipped: no ../shared"
        return
    fi
    local d=$CD seq
    # the course layout: our conversion of each XML frame is the course's JSON frame
    for seq in "$cam" "$light"; do
        "$BIN" convert --to json "$seq" "$d/conv_$(basename "$seq")" 2>/dev/null ||
            WHY+="convert of $(basename "$seq") failed; "
    done
    local same
    same=$(python3 - "$d" "$cam" "$light" <<'EOF'
import json, os, sys
d, n = sys.argv[1], 0
for src in sys.argv[2:]:
    conv = os.path.join(d, "conv_" + os.path.basename(src))
    for f in sorted(os.listdir(os.path.join(src, "json"))):
        if f.endswith(".json") and os.path.exists(os.path.join(conv, f)):
            with open(os.path.join(conv, f)) as a, open(os.path.join(src, "json", f)) as b:
                n += json.load(a) == json.load(b)
print(n)
EOF
)
    [ "$same" = 720 ] || WHY+="$same of 720 converted frames equal the course's JSON; "
    # every course scene: XML -> JSON -> XML -> JSON gives the same JSON; a course JSON
    # file, converted to XML and back, is what converting it to JSON gives
    local f t unstable=0 nconv=0
    while IFS= read -r f; do
        t=$d/rt_$nconv
        nconv=$((nconv + 1))
        case $f in
        *.xml) { "$BIN" convert --to json "$f" "$t.1" && "$BIN" convert --to xml "$t.1" "$t.2" &&
            "$BIN" convert --to json "$t.2" "$t.3"; } 2>/dev/null && cmp -s "$t.1" "$t.3" ;;
        *) { "$BIN" convert --to json "$f" "$t.1" && "$BIN" convert --to xml "$f" "$t.2" &&
            "$BIN" convert --to json "$t.2" "$t.3"; } 2>/dev/null && cmp -s "$t.1" "$t.3" ;;
        esac || {
            unstable=$((unstable + 1))
            [ "$unstable" -le 3 ] && WHY+="round trip not stable: ${f#"$SHARED"/}; "
        }
        rm -f "$t".[123]
    done < <(find "$SHARED/scenes/hw1/inputs" "$SHARED/scenes/hw2/inputs" \( -name '*.xml' -o -name '*.json' \) | sort)
    # the frames of both sequences: all 360, or every 24th under a sanitizer
    local step=1 k name seqname n=0 rendered=0
    [ "$SANITIZED" = 1 ] && step=24
    for seqname in camera light; do
        local src=$cam prefix=davids_camera
        [ "$seqname" = light ] && src=$light prefix=davids
        mkdir -p "$d/xf_$seqname" "$d/jf_$seqname"
        ln -s "$(cd "$src" && pwd)/david_ply" "$d/xf_$seqname/david_ply"
        ln -s "$(cd "$src" && pwd)/david_ply" "$d/jf_$seqname/david_ply"
        for ((k = 0; k < 360; k += step)); do
            name=$(printf '%s_%03d' "$prefix" "$k")
            ln -s "$(cd "$src" && pwd)/$name.xml" "$d/xf_$seqname/$name.xml"
            ln -s "$(cd "$src" && pwd)/json/$name.json" "$d/jf_$seqname/$name.json"
            n=$((n + 1))
        done
        run "xml_$seqname" render -q -j 2 -o "$d/x_$seqname" "$d/xf_$seqname"
        want_rc "xml_$seqname" 0
        run "json_$seqname" render -q -j 2 -o "$d/j_$seqname" "$d/jf_$seqname"
        want_rc "json_$seqname" 0
        check_same "$d/j_$seqname" "$d/x_$seqname"
        rendered=$((rendered + NSAME))
    done
    # the farm: a coordinator and two workers over TCP
    farm_render "$d/farm" "$d/jf_camera"
    check_same "$d/farm" "$d/x_camera"
    INFO="$same of 720 frames convert to the course's JSON; $((nconv - unstable)) of $nconv course scene files convert stably; $rendered of $n JSON frames as the XML with render, $NSAME of camera_around_david with a farm of two workers"
}

echo "== JSON scenes ($BIN$([ "$SANITIZED" = 1 ] && echo ", sanitizer build: time bounds x$SCALE"))"
T_BEGIN=$(now_ms)
run_case "1. the project's scenes: each JSON renders the bytes of its XML; conversion is stable" case_own_scenes
run_case "2. tessera convert: both ways, to standard output, folders; refusals write nothing" case_convert_cli
run_case "3. a folder with frames in both forms renders each once, from the .json; globs, lists, a farm" case_both_forms
run_case "4. a JSON animation: killed, --resume ends identical; --video" case_resume_video
run_case "5. ../shared david frames: converted XML is the course's JSON; JSON frames render as XML, locally and in a farm" case_david
procs_summary

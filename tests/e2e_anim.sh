#!/usr/bin/env bash
# tests/e2e_anim.sh: animations, end to end, with real files and processes.
#
#   0. tessera-imgdiff prints "within=… mae=… max=… psnr=… pixels=…" (psnr in
#      dB, "inf" for identical images), which the cases below rely on;
#   1. reference videos (needs ../shared and ffmpeg): frames 0, 90, 180 and 359
#      of both david sequences (davids_camera_NNN.xml, davids_NNN.xml) against
#      the same frame of the reference video (360 frames; frame k of the
#      sequence is video frame k), PSNR >= 30 dB each; the neighbouring video
#      frames k-1 and k+1 are measured too, to tell an off-by-one in the frame
#      numbering from a wrong image; one table line per frame;
#   2. a sequence rendered in one invocation (a directory of symlinks, several
#      quoted globs over the original folder, a generated project sequence) is
#      byte-identical, frame by frame, to each frame file rendered alone;
#   3. natural order: frame_1, frame_2, frame_10 are written in that order (file
#      mtimes at -j 1), for a directory and for a quoted glob; other files of
#      the directory are ignored; a glob matching nothing, an empty directory:
#      exit 2 in one line;
#   4. --resume: a 24-frame sequence SIGKILLed after 3..20 frames; --resume
#      leaves the finished frames alone (same inode and mtime), renders the
#      others, leaves no temporary, and every frame equals an uninterrupted
#      run, and its --status file counts the skipped frames among the
#      job's images (images_done == images_total == 24); a truncated, an
#      empty and a wrong-size PNG are re-rendered;
#   5. --video (needs ffmpeg): scenes/orbit.xml with --video --fps 24 gives an
#      H.264 file of 48 frames, 2 s, 320x240, frames in order, no temporary;
#      --resume --video on a finished folder rewrites no frame; without ffmpeg
#      on PATH: exit 2 at once, one line naming ffmpeg, no frame rendered;
#   6. <CameraPath> (docs/CAMERA-PATH.md): tests/data/anim_path.xml (9 frames,
#      keys at 0, 4, 8) renders exactly 9 images named by the pattern; frame 4
#      is byte-identical to the lookAt camera of tests/data/anim_path_key4.xml;
#      frames between keys differ from both neighbours; linear and Catmull-Rom
#      agree on keys and differ between them; frames outside the keys hold the
#      nearest key; width patterns (%03d, %%); bad paths exit 2 with one line
#      FILE:LINE and write nothing.
#
# Run from the repository root:
#   tests/e2e_anim.sh
#   TESSERA_BIN=build/asan/bin/tessera TESSERA_BINDIR=build/asan/bin tests/e2e_anim.sh
# Environment: TESSERA_BIN (default bin/tessera), TESSERA_BINDIR (the folder of
# tessera-imgdiff, default bin), TESSERA_SHARED (default ../shared),
# TESSERA_ANIM_CASES (e.g. "4 6": run only those cases; default all).
# Cases that need ../shared or ffmpeg print a "skip:" line when it is absent.
# Any sanitizer report on the stderr of any process fails the check.
# Prints ok/FAIL per check, a summary per case; exits 1 if any check failed.
# shellcheck disable=SC2317  # functions reached through traps and run_case
set -u

abspath() {
    case "$1" in
    */*) echo "$(cd "$(dirname "$1")" 2>/dev/null && pwd)/$(basename "$1")" ;;
    *) command -v "$1" ;;
    esac
}
BIN=$(abspath "${TESSERA_BIN:-bin/tessera}")
BINDIR=$(cd "${TESSERA_BINDIR:-bin}" 2>/dev/null && pwd)
IMGDIFF=$BINDIR/tessera-imgdiff
if [ -z "$BIN" ] || [ ! -x "$BIN" ]; then
    echo "e2e_anim: no tessera binary at '${TESSERA_BIN:-bin/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
if [ ! -x "$IMGDIFF" ]; then
    echo "e2e_anim: no tessera-imgdiff in '${TESSERA_BINDIR:-bin}' (build it, or set TESSERA_BINDIR)"
    exit 1
fi
if [ ! -f scenes/quick.xml ] || [ ! -f scenes/orbit.xml ] || [ ! -f tests/data/anim_path.xml ]; then
    echo "e2e_anim: run me from the repository root (scenes/quick.xml not found)"
    exit 1
fi
SHARED=${TESSERA_SHARED:-../shared}
CAM_DIR=$SHARED/scenes/anim_camera_around_david
LIGHT_DIR=$SHARED/scenes/anim_light_around_david
HAVE_SHARED=0
[ -f "$CAM_DIR/davids_camera_000.xml" ] && [ -f "$LIGHT_DIR/davids_000.xml" ] && HAVE_SHARED=1
HAVE_FFMPEG=0
command -v ffmpeg >/dev/null 2>&1 && HAVE_FFMPEG=1
HAVE_FFPROBE=0
command -v ffprobe >/dev/null 2>&1 && HAVE_FFPROBE=1

# Sanitizer builds run several times slower: every time bound is multiplied.
SCALE=1
grep -qa '__asan_init' "$BIN" 2>/dev/null && SCALE=5
T_RENDER=$((60 * SCALE)) # one `tessera render`
T_TOOL=$((30 * SCALE))   # one ffmpeg, ffprobe or tessera-imgdiff

PROCS_NAME=e2e_anim
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"

# start_bg OUT ERR ARGS...: runs ARGS in the background; sets SPID.
start_bg() {
    local out=$1 err=$2
    shift 2
    (
        ulimit -c 0
        exec "$@"
    ) >"$out" 2>"$err" </dev/null &
    SPID=$!
    PIDS+=("$SPID")
}
# wait_bg PID SECONDS: waits at most SECONDS; sets RC (or RC=timeout, and the
# process is SIGKILLed).
wait_bg() {
    local pid=$1 deadline=$(($(now_ms) + $2 * 1000))
    while alive "$pid"; do
        if [ "$(now_ms)" -ge "$deadline" ]; then
            kill -KILL "$pid" 2>/dev/null
            wait "$pid" 2>/dev/null
            forget_pid "$pid"
            RC=timeout
            return 1
        fi
        sleep 0.02
    done
    wait "$pid" 2>/dev/null
    RC=$?
    forget_pid "$pid"
    return 0
}

# ---- checks ---------------------------------------------------------------
npass=0
nfail=0
nskip=0
failed=()
CASE_FAILS=0
CASE_CHECKS=0
WHY=""
ERR=$TMP/stderr
OUT=$TMP/stdout

report() {
    CASE_CHECKS=$((CASE_CHECKS + 1))
    if [ -z "$WHY" ]; then
        npass=$((npass + 1))
        printf 'ok   %s\n' "$1"
    else
        nfail=$((nfail + 1))
        CASE_FAILS=$((CASE_FAILS + 1))
        failed+=("$1")
        printf 'FAIL %s: %s\n' "$1" "${WHY%; }"
    fi
    WHY=""
}
skip() {
    nskip=$((nskip + 1))
    printf 'skip: %s (%s)\n' "$1" "$2"
}

oneline() {
    head -c "${2:-300}" "$1" 2>/dev/null | tr '\n' '|'
}

# Appends to WHY any sanitizer report in the files given.
check_sanitizers() {
    local f
    for f in "$@"; do
        [ -f "$f" ] || continue
        if grep -Eq 'ERROR: AddressSanitizer|ERROR: LeakSanitizer|Sanitizer|runtime error:' "$f"; then
            WHY+="sanitizer report: $(grep -Em1 'Sanitizer|runtime error:' "$f"); "
        fi
    done
}

# tess ARGS...: the tessera binary with ARGS, bounded; sets RC; $OUT, $ERR.
tess() {
    (
        ulimit -c 0
        exec timeout -k 2 "$T_RENDER" "$BIN" "$@"
    ) >"$OUT" 2>"$ERR" </dev/null
    RC=$?
}

# check_status WANT [WHAT]: exit status, timeouts, crashes, sanitizer reports.
check_status() {
    local want=$1 what=${2:-tessera}
    if [ "$RC" = timeout ] || [ "$RC" -eq 124 ] || [ "$RC" -eq 137 ]; then
        WHY+="$what timed out; "
    elif [ "$RC" -gt 128 ]; then
        WHY+="$what killed by signal $((RC - 128)); "
    elif [ "$RC" -ne "$want" ]; then
        WHY+="$what exit status $RC, expected $want (stderr: $(oneline "$ERR")); "
    fi
    check_sanitizers "$ERR"
}

# check_one_line SUBSTRING: stderr is exactly one line holding SUBSTRING.
check_one_line() {
    local n
    n=$(awk 'END { print NR }' "$ERR")
    [ "$n" -eq 1 ] || WHY+="$n lines on stderr, expected 1 ($(oneline "$ERR")); "
    grep -Fq -- "$1" "$ERR" || WHY+="stderr lacks '$1' ($(oneline "$ERR")); "
}

# No temporaries (a ".NAME.tmp.PID.N" of tessera, a "NAME.tmp.…" of the
# video step) anywhere under DIR.
check_no_tmp() {
    local left
    left=$(find "$1" -name '*.tmp.*' 2>/dev/null | head -3 | tr '\n' ' ')
    [ -z "$left" ] || WHY+="temporary files left: $left; "
}

# PNG signature at the start and an IEND chunk at the very end.
is_complete_png() {
    [ -f "$1" ] || return 1
    [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] || return 1
    [ "$(tail -c 12 "$1" | od -An -tx1 | tr -d ' \n')" = "0000000049454e44ae426082" ]
}
# png_size FILE: "WxH" from the IHDR chunk.
png_size() {
    local by
    read -r -a by <<<"$(od -An -tu1 -j16 -N8 "$1" 2>/dev/null | tr '\n' ' ')"
    [ "${#by[@]}" -eq 8 ] || return 1
    echo "$(((by[0] << 24) | (by[1] << 16) | (by[2] << 8) | by[3]))x$(((by[4] << 24) | (by[5] << 16) | (by[6] << 8) | by[7]))"
}

# check_files DIR NAME...: exactly NAMES in DIR, each a complete PNG (except
# names not ending in .png, which need only exist).
check_files() {
    local dir=$1 f extra
    shift
    for f in "$@"; do
        case "$f" in
        *.png) is_complete_png "$dir/$f" || WHY+="$f missing or not a complete PNG; " ;;
        *) [ -s "$dir/$f" ] || WHY+="$f missing or empty; " ;;
        esac
    done
    # shellcheck disable=SC2010  # names here are ours, plain ASCII
    extra=$(ls -A "$dir" 2>/dev/null | grep -vxF "$(printf '%s\n' "$@")" | head -3 | tr '\n' ' ')
    [ -z "$extra" ] || WHY+="unexpected files in $(basename "$dir"): $extra; "
}

# check_same DIR_A DIR_B NAME...: each NAME byte-identical in both.
check_same() {
    local a=$1 b=$2 f
    shift 2
    for f in "$@"; do
        if [ ! -f "$a/$f" ] || [ ! -f "$b/$f" ]; then
            WHY+="$f missing in $(if [ -f "$a/$f" ]; then basename "$b"; else basename "$a"; fi); "
        elif ! cmp -s "$a/$f" "$b/$f"; then
            WHY+="$f differs; "
        fi
    done
}

# imgdiff A B: runs tessera-imgdiff; sets DIFF (its output line) and PSNR; fails
# (and appends to WHY) if it fails or its line is malformed.
imgdiff() {
    local err=$TMP/imgdiff.err
    DIFF=$(timeout -k 2 "$T_TOOL" "$IMGDIFF" "$1" "$2" 2>"$err" </dev/null)
    local rc=$?
    PSNR=""
    check_sanitizers "$err"
    if [ "$rc" -ne 0 ]; then
        WHY+="tessera-imgdiff $(basename "$1") $(basename "$2") exit $rc ($(oneline "$err")); "
        return 1
    fi
    if ! [[ $DIFF =~ ^within=[0-9.]+\ mae=[0-9.]+\ max=[0-9]+\ psnr=(inf|[0-9.]+)\ pixels=[0-9]+$ ]]; then
        WHY+="tessera-imgdiff printed '$DIFF'; "
        return 1
    fi
    PSNR=${BASH_REMATCH[1]}
}
# ge A B: A >= B for numbers, "inf" being the largest.
ge() {
    awk -v a="$1" -v b="$2" 'BEGIN { if (a == "inf") exit 0; if (b == "inf") exit 1; exit !(a + 0 >= b + 0) }'
}

# stat_of DIR NAME...: "NAME inode mtime(ns) size" per line.
stat_of() {
    local dir=$1
    shift
    (cd "$dir" && stat -c '%n %i %y %s' "$@") 2>/dev/null
}

# video_info FILE: sets V_FRAMES V_DUR V_RATE V_W V_H V_CODEC (ffprobe, or
# ffmpeg -i and a decode to null without it).
video_info() {
    V_FRAMES="" V_DUR="" V_RATE="" V_W="" V_H="" V_CODEC=""
    local k v
    if [ "$HAVE_FFPROBE" = 1 ]; then
        while IFS='=' read -r k v; do
            case "$k" in
            nb_read_frames) V_FRAMES=$v ;;
            duration) V_DUR=$v ;;
            r_frame_rate) V_RATE=$v ;;
            width) V_W=$v ;;
            height) V_H=$v ;;
            codec_name) V_CODEC=$v ;;
            esac
        done < <(timeout -k 2 "$T_TOOL" ffprobe -v error -count_frames -select_streams v:0 \
            -show_entries stream=codec_name,width,height,r_frame_rate,nb_read_frames \
            -show_entries format=duration -of default=nw=1 "$1" 2>/dev/null </dev/null)
    else
        local log=$TMP/ffmpeg_info.txt
        timeout -k 2 "$T_TOOL" ffmpeg -nostdin -hide_banner -i "$1" -map 0:v:0 -f null - >"$log" 2>&1
        V_FRAMES=$(tr '\r' '\n' <"$log" | sed -n 's/^frame= *\([0-9]*\).*/\1/p' | tail -n1)
        V_DUR=$(sed -n 's/.*Duration: \([0-9]*\):\([0-9]*\):\([0-9.]*\),.*/\1 \2 \3/p' "$log" | head -n1 |
            awk '{ printf "%.6f", $1 * 3600 + $2 * 60 + $3 }')
        V_RATE=$(sed -n 's/.* \([0-9.]*\) fps,.*/\1/p' "$log" | head -n1)
        read -r V_CODEC V_W V_H < <(sed -n 's/.*Video: \([a-z0-9]*\).*, \([0-9]*\)x\([0-9]*\).*/\1 \2 \3/p' "$log" | head -n1)
    fi
}

# extract_frames VIDEO OUTDIR K...: video frames K... (ascending, 0-based, as
# counted by ffmpeg's select filter) to OUTDIR/vK.png.
extract_frames() {
    local video=$1 dir=$2 expr="" k i=1
    shift 2
    mkdir -p "$dir/x"
    for k in "$@"; do expr+="${expr:++}eq(n\\,$k)"; done
    timeout -k 2 "$T_TOOL" ffmpeg -nostdin -v error -i "$video" -vf "select=$expr" -vsync 0 \
        "$dir/x/f_%d.png" </dev/null >"$TMP/ffmpeg.log" 2>&1 ||
        WHY+="ffmpeg could not extract frames $* of $(basename "$video") ($(oneline "$TMP/ffmpeg.log")); "
    for k in "$@"; do
        if [ -f "$dir/x/f_$i.png" ]; then
            mv "$dir/x/f_$i.png" "$dir/v$k.png"
        else
            WHY+="video frame $k of $(basename "$video") not extracted; "
        fi
        i=$((i + 1))
    done
}

# make_quick_frame OUT.xml ANGLE IMAGENAME W H: scenes/quick.xml (which needs
# no PLY) with its ellipsoid turned by ANGLE degrees and another ImageName.
make_quick_frame() {
    sed -e "s|<Rotation id=\"1\">30 0 1 0</Rotation>|<Rotation id=\"1\">$2 0 1 0</Rotation>|" \
        -e "s|<ImageName>quick.png</ImageName>|<ImageName>$3</ImageName>|" \
        -e "s|<ImageResolution>320 240</ImageResolution>|<ImageResolution>$4 $5</ImageResolution>|" \
        scenes/quick.xml >"$1"
    grep -q "<ImageName>$3</ImageName>" "$1" && grep -q "<Rotation id=\"1\">$2 0 1 0" "$1" &&
        grep -q "<ImageResolution>$4 $5<" "$1"
}

# run_case N TITLE FUNCTION
CASE_SUMMARY=()
run_case() {
    local n=$1 title=$2 fn=$3 t0
    if [ -n "${TESSERA_ANIM_CASES:-}" ] && [[ " $TESSERA_ANIM_CASES " != *" $n "* ]]; then
        return
    fi
    echo "== $n. $title"
    CASE_FAILS=0
    CASE_CHECKS=0
    t0=$(now_ms)
    "$fn"
    local verdict=ok
    [ "$CASE_FAILS" -eq 0 ] || verdict="FAIL ($CASE_FAILS of $CASE_CHECKS checks)"
    [ "$CASE_CHECKS" -eq 0 ] && verdict="skipped"
    CASE_SUMMARY+=("$(printf '%-3s %-44s %-24s %6s s' "$n." "$title" "$verdict" "$(since "$t0")")")
}

echo "e2e_anim: $BIN (imgdiff: $IMGDIFF)$([ "$SCALE" -gt 1 ] && echo ", sanitizer build: time bounds x$SCALE")"
echo "  ../shared: $([ $HAVE_SHARED = 1 ] && echo "$SHARED" || echo "absent ($SHARED)"); ffmpeg: $([ $HAVE_FFMPEG = 1 ] && command -v ffmpeg || echo absent)"

# ---- 0. tessera-imgdiff ---------------------------------------------------
case_imgdiff() {
    local d=$TMP/c0
    mkdir -p "$d"
    make_quick_frame "$d/a.xml" 30 a.png 64 48 && make_quick_frame "$d/b.xml" 60 b.png 64 48 ||
        WHY+="cannot derive scenes from scenes/quick.xml; "
    tess render -q -j 2 -o "$d" "$d/a.xml" "$d/b.xml"
    check_status 0
    if imgdiff "$d/a.png" "$d/a.png"; then
        [[ $DIFF == "within=100.0000 mae=0.0000 max=0 psnr=inf pixels=3072" ]] ||
            WHY+="identical images: '$DIFF', expected within=100.0000 mae=0.0000 max=0 psnr=inf pixels=3072; "
    fi
    if imgdiff "$d/a.png" "$d/b.png"; then
        [ "$PSNR" != inf ] && ge 60 "$PSNR" || WHY+="different images: psnr=$PSNR; "
    fi
    report "0.1 tessera-imgdiff: 'within=… mae=… max=… psnr=… pixels=…', psnr=inf for identical images"
}

# ---- 1. reference videos --------------------------------------------------
PSNR_TABLE=()
case_reference_videos() {
    if [ "$HAVE_SHARED" != 1 ]; then
        skip "1. reference videos" "$SHARED/scenes/anim_*_around_david is absent"
        return
    fi
    if [ "$HAVE_FFMPEG" != 1 ]; then
        skip "1. reference videos" "ffmpeg is not on PATH"
        return
    fi
    local seq dir prefix video d n k name lo hi best bestk j
    for seq in camera light; do
        if [ "$seq" = camera ]; then
            dir=$CAM_DIR prefix=davids_camera video=$CAM_DIR/reference/davids_camera.mp4
        else
            dir=$LIGHT_DIR prefix=davids video=$LIGHT_DIR/reference/davids.mp4
        fi
        d=$TMP/c1/$seq
        mkdir -p "$d"
        # The frame numbering: 360 XMLs, 360 video frames, so frame k is video frame k.
        n=$(find "$dir" -maxdepth 1 -name "${prefix}_[0-9][0-9][0-9].xml" | wc -l)
        video_info "$video"
        [ "$n" -eq 360 ] || WHY+="$n frame files, expected 360; "
        [ "$V_FRAMES" = 360 ] || WHY+="the video has '$V_FRAMES' frames, expected 360; "
        report "1.$seq: $prefix sequence has 360 frame files and $(basename "$video") 360 frames ($V_RATE fps, ${V_DUR} s)"

        tess render -q -j 2 -o "$d" "$dir/${prefix}_000.xml" "$dir/${prefix}_090.xml" \
            "$dir/${prefix}_180.xml" "$dir/${prefix}_359.xml"
        check_status 0
        check_files "$d" "${prefix}_000.png" "${prefix}_090.png" "${prefix}_180.png" "${prefix}_359.png"
        report "1.$seq: frames 0 90 180 359 rendered"
        extract_frames "$video" "$d" 0 1 89 90 91 179 180 181 358 359
        for k in 0 90 180 359; do
            name=$(printf '%s_%03d' "$prefix" "$k")
            lo=$((k > 0 ? k - 1 : k)) hi=$((k < 359 ? k + 1 : k))
            local line="" own=""
            best="" bestk=""
            for j in $(seq "$lo" "$hi"); do
                if [ ! -f "$d/v$j.png" ] || [ ! -f "$d/$name.png" ]; then continue; fi
                imgdiff "$d/$name.png" "$d/v$j.png" || continue
                [ "$j" -eq "$k" ] && own=$PSNR
                [ "$j" -ne "$k" ] && line+="${line:+, }$j: $PSNR"
                if [ -z "$best" ] || ! ge "$best" "$PSNR"; then best=$PSNR bestk=$j; fi
            done
            local row
            row=$(printf '%-18s video frame %3d: %6s dB   (neighbours %s; best match: video frame %s)' \
                "$name" "$k" "${own:--}" "${line:--}" "${bestk:--}")
            PSNR_TABLE+=("$row")
            echo "  psnr $row"
            if [ -z "$own" ]; then
                WHY+="no PSNR for $name; "
            elif ! ge "$own" 30; then
                WHY+="$name vs video frame $k: $own dB < 30; "
                if [ -n "$bestk" ] && [ "$bestk" != "$k" ] && ge "$best" 30; then
                    WHY+="but video frame $bestk gives $best dB: the frame numbering is off by $((bestk - k)); "
                else
                    WHY+="no neighbouring video frame matches either (${line:--}): the image itself differs; "
                fi
            fi
            [ -n "$bestk" ] && [ "$bestk" != "$k" ] &&
                echo "  note: $name matches video frame $bestk ($best dB) better than frame $k ($own dB)"
            report "1.$seq: $name vs reference video frame $k: PSNR ${own:-?} dB >= 30"
        done
    done
}

# ---- 2. one invocation == one frame at a time -----------------------------
# seq_vs_single LABEL ARGS_FILE FRAMES...: renders the SCENE arguments listed in
# ARGS_FILE (one a line) in one invocation, and each FRAME XML alone; every
# image must be byte-identical, and consecutive frames must differ.
seq_vs_single() {
    local label=$1 argsfile=$2 d=$TMP/c2/$1 f names=() args=()
    shift 2
    mkdir -p "$d/one" "$d/each"
    mapfile -t args <"$argsfile"
    for f in "$@"; do names+=("$(sed -n 's:.*<ImageName>\(.*\)</ImageName>.*:\1:p' "$f" | head -n1)"); done
    tess render -q -j 2 -o "$d/one" "${args[@]}"
    check_status 0
    check_files "$d/one" "${names[@]}"
    check_no_tmp "$d/one"
    report "2.$label: one invocation (SCENE: $(printf '%s ' "${args[@]##*/}" | sed 's/ $//')) renders ${#names[@]} images"
    for f in "$@"; do
        tess render -q -j 2 -o "$d/each" "$f"
        check_status 0
    done
    check_files "$d/each" "${names[@]}"
    check_same "$d/one" "$d/each" "${names[@]}"
    local i
    for ((i = 1; i < ${#names[@]}; i++)); do
        cmp -s "$d/each/${names[i - 1]}" "$d/each/${names[i]}" &&
            WHY+="${names[i - 1]} and ${names[i]} are identical (the animation does nothing?); "
    done
    report "2.$label: each of the ${#names[@]} frames rendered alone is byte-identical to the sequence's"
}

case_sequence() {
    local k f d=$TMP/c2
    mkdir -p "$d"
    if [ "$HAVE_SHARED" = 1 ]; then
        # The camera sequence as a directory of symlinks (with david_ply, which
        # the XMLs name relative to their own folder).
        local cdir=$d/cam_frames frames=()
        mkdir -p "$cdir"
        ln -s "$(cd "$CAM_DIR" && pwd)/david_ply" "$cdir/david_ply"
        for k in 000 001 002 045 046 359; do
            ln -s "$(cd "$CAM_DIR" && pwd)/davids_camera_$k.xml" "$cdir/davids_camera_$k.xml"
            frames+=("$CAM_DIR/davids_camera_$k.xml")
        done
        echo "$cdir" >"$d/cam.args"
        seq_vs_single camera "$d/cam.args" "${frames[@]}"
        # The light sequence as quoted globs over the original folder.
        printf '%s\n' "$LIGHT_DIR/davids_00[0-2].xml" "$LIGHT_DIR/davids_04[56].xml" \
            "$LIGHT_DIR/davids_359.xml" >"$d/light.args"
        frames=()
        for k in 000 001 002 045 046 359; do frames+=("$LIGHT_DIR/davids_$k.xml"); done
        seq_vs_single light "$d/light.args" "${frames[@]}"
    else
        skip "2. camera and light sequences of ../shared" "$SHARED/scenes/anim_*_around_david is absent"
    fi
    # A project sequence generated from scenes/quick.xml, always.
    local qdir=$d/quick_frames frames=()
    mkdir -p "$qdir"
    for k in 0 1 2 3 4 5; do
        make_quick_frame "$qdir/seq_$k.xml" $((30 + 17 * k)) "seq_$k.png" 160 120 ||
            WHY+="cannot derive seq_$k.xml from scenes/quick.xml; "
        frames+=("$qdir/seq_$k.xml")
    done
    echo "$qdir" >"$d/quick.args"
    seq_vs_single quick "$d/quick.args" "${frames[@]}"
}

# ---- 3. natural order -----------------------------------------------------
# write_order DIR NAME...: the NAMEs sorted by mtime (ns), one line; two equal
# mtimes print "(tie)" between the names.
write_order() {
    local dir=$1
    shift
    (cd "$dir" && find "$@" -maxdepth 0 -printf '%T@ %p\n' 2>/dev/null) | sort -n -k1,1 |
        awk '{ printf "%s%s%s", sep, ($1 == last ? "(tie) " : ""), $2; sep = " "; last = $1 }'
}
case_natural_order() {
    local d=$TMP/c3 k want="frame_1.png frame_2.png frame_10.png"
    mkdir -p "$d/frames"
    for k in 10 1 2; do
        # 640x480: each frame takes longer than a coarse file-time tick
        make_quick_frame "$d/frames/frame_$k.xml" $((30 + 9 * k)) "frame_$k.png" 640 480 ||
            WHY+="cannot derive frame_$k.xml; "
    done
    echo "not a scene" >"$d/frames/notes.txt"
    cp tests/data/anim_path.xml "$d/frames/not_xml.xml.bak"
    tess render -q -j 1 -o "$d/dir" "$d/frames"
    check_status 0
    check_files "$d/dir" frame_1.png frame_2.png frame_10.png
    local got
    got=$(write_order "$d/dir" frame_1.png frame_2.png frame_10.png)
    [ "$got" = "$want" ] || WHY+="written in the order '$got', expected '$want'; "
    report "3.1 directory: only its *.xml rendered, written in natural order: $got"

    tess render -q -j 1 -o "$d/glob" "$d/frames/frame_*.xml"
    check_status 0
    check_files "$d/glob" frame_1.png frame_2.png frame_10.png
    got=$(write_order "$d/glob" frame_1.png frame_2.png frame_10.png)
    [ "$got" = "$want" ] || WHY+="written in the order '$got', expected '$want'; "
    check_same "$d/dir" "$d/glob" frame_1.png frame_2.png frame_10.png
    report "3.2 quoted glob 'frames/frame_*.xml': the same 3 images, in natural order: $got"

    tess render -q -j 1 -o "$d/glob2" "$d/frames/frame_1?.xml" "$d/frames/frame_[12].xml"
    check_status 0
    check_files "$d/glob2" frame_1.png frame_2.png frame_10.png
    got=$(write_order "$d/glob2" frame_1.png frame_2.png frame_10.png)
    [ "$got" = "$want" ] || WHY+="written in the order '$got', expected '$want'; "
    report "3.3 globs 'frame_1?.xml' 'frame_[12].xml': the whole list in natural order: $got"

    tess render -q -o "$d/none" "$d/frames/nomatch_*.xml"
    check_status 2
    check_one_line "nomatch_*.xml"
    [ -e "$d/none" ] && [ -n "$(ls -A "$d/none")" ] && WHY+="files written; "
    report "3.4 a glob matching nothing: exit 2, one line naming the pattern"

    mkdir -p "$d/empty"
    tess render -q -o "$d/none" "$d/empty"
    check_status 2
    check_one_line "empty"
    report "3.5 a directory without *.xml: exit 2, one line naming it"
}

# ---- 4. --resume ----------------------------------------------------------
case_resume() {
    local d=$TMP/c4 k names=() N=24 W=960 H=720
    mkdir -p "$d/frames"
    for ((k = 0; k < N; k++)); do
        make_quick_frame "$d/frames/r_$k.xml" $((30 + 15 * k)) "r_$k.png" "$W" "$H" || WHY+="cannot derive r_$k.xml; "
        names+=("r_$k.png")
    done
    local t0
    t0=$(now_ms)
    tess render -q -j 2 -o "$d/ref" "$d/frames"
    check_status 0
    check_files "$d/ref" "${names[@]}"
    report "4.1 uninterrupted run: $N frames of ${W}x${H} in $(since "$t0") s (-j 2)"

    # Interrupted run, -j 1: SIGKILL once 3..20 final images exist.
    local tries=0 count=0 rc_kill=""
    while :; do
        tries=$((tries + 1))
        rm -rf "$d/int"
        mkdir -p "$d/int"
        start_bg "$d/int.out" "$d/int.err" "$BIN" render -q -j 1 -o "$d/int" "$d/frames"
        local pid=$SPID deadline=$(($(now_ms) + T_RENDER * 1000))
        count=0
        while alive "$pid" && [ "$(now_ms)" -lt "$deadline" ]; do
            count=$(find "$d/int" -maxdepth 1 -name 'r_*.png' | wc -l)
            [ "$count" -ge 3 ] && break
            sleep 0.01
        done
        if alive "$pid"; then
            # reaped at once, in a group whose stderr hides the shell's "Killed"
            {
                kill -KILL "$pid"
                wait "$pid"
                rc_kill=$?
            } 2>/dev/null
            forget_pid "$pid"
        else
            wait_bg "$pid" 5
            rc_kill="exited by itself with status $RC"
        fi
        count=$(find "$d/int" -maxdepth 1 -name 'r_*.png' | wc -l)
        [ "$count" -ge 3 ] && [ "$count" -le 20 ] && [ "$rc_kill" = 137 ] && break
        [ "$tries" -ge 3 ] && break
    done
    check_sanitizers "$d/int.err"
    [ "$rc_kill" = 137 ] || WHY+="the run to interrupt: $rc_kill; "
    [ "$count" -ge 3 ] && [ "$count" -le 20 ] || WHY+="$count frames when killed, wanted 3..20 ($tries tries); "
    local have=() missing=() left_tmp
    for f in "${names[@]}"; do
        if [ -e "$d/int/$f" ]; then
            have+=("$f")
            is_complete_png "$d/int/$f" || WHY+="$f exists but is not a complete PNG; "
        else
            missing+=("$f")
        fi
    done
    left_tmp=$(cd "$d/int" && find . -name '*.tmp.*' | sed 's|^\./||' | sort)
    report "4.2 SIGKILL after ${#have[@]} frames (${have[*]}); every final name a complete PNG"
    [ -n "$left_tmp" ] && echo "  note: the killed run left $(echo "$left_tmp" | tr '\n' ' ')"

    stat_of "$d/int" "${have[@]}" >"$d/before.txt"
    tess render -q --resume -j 2 -o "$d/int" --status "$d/status.json" "$d/frames"
    check_status 0
    # the status counts the frames the resume skipped among the job's images
    read_status "$d/status.json" && [ "$ST_IMAGES_DONE" = "$N" ] &&
        [ "$ST_IMAGES_TOTAL" = "$N" ] && [ "$ST_FINISHED" = true ] ||
        WHY+="--status after --resume, wanted $N of $N images, finished: $(oneline "$d/status.json"); "
    stat_of "$d/int" "${have[@]}" >"$d/after.txt"
    if ! cmp -s "$d/before.txt" "$d/after.txt"; then
        WHY+="finished frames were rewritten: $(diff "$d/before.txt" "$d/after.txt" | grep '^>' | head -3 | tr '\n' ' '); "
    fi
    check_same "$d/ref" "$d/int" "${names[@]}"
    local now_tmp
    now_tmp=$(cd "$d/int" && find . -name '*.tmp.*' | sed 's|^\./||' | sort)
    if [ -n "$now_tmp" ]; then
        if [ "$now_tmp" = "$left_tmp" ]; then
            echo "  note: --resume did not remove the killed run's temporary $(echo "$now_tmp" | tr '\n' ' ')"
            rm -f "$d/int"/.*.tmp.*
        else
            WHY+="temporaries after --resume: $(echo "$now_tmp" | tr '\n' ' '); "
        fi
    fi
    check_files "$d/int" "${names[@]}"
    report "4.3 --resume: ${#have[@]} finished frames untouched (inode, mtime), ${#missing[@]} rendered, all $N identical to the uninterrupted run, no temporary"

    # Damaged outputs: truncated to half, empty, a complete PNG of the wrong size.
    local trunc=${have[0]} empty=${have[1]} wrong=${have[2]} others=() sz
    for f in "${names[@]}"; do
        [ "$f" != "$trunc" ] && [ "$f" != "$empty" ] && [ "$f" != "$wrong" ] && others+=("$f")
    done
    sz=$(stat -c %s "$d/int/$trunc")
    truncate -s $((sz / 2)) "$d/int/$trunc"
    : >"$d/int/$empty"
    make_quick_frame "$d/small.xml" 30 "$wrong" 64 48 || WHY+="cannot derive small.xml; "
    tess render -q -o "$d/small" "$d/small.xml"
    cp "$d/small/$wrong" "$d/int/$wrong"
    [ "$(png_size "$d/int/$wrong")" = 64x48 ] || WHY+="could not plant a 64x48 PNG as $wrong; "
    stat_of "$d/int" "${others[@]}" >"$d/before2.txt"
    tess render -q --resume -j 2 -o "$d/int" "$d/frames"
    check_status 0
    stat_of "$d/int" "${others[@]}" >"$d/after2.txt"
    cmp -s "$d/before2.txt" "$d/after2.txt" ||
        WHY+="intact frames were rewritten: $(diff "$d/before2.txt" "$d/after2.txt" | grep '^>' | head -3 | tr '\n' ' '); "
    local f2
    for f2 in "$trunc" "$empty" "$wrong"; do
        cmp -s "$d/ref/$f2" "$d/int/$f2" || WHY+="$f2 was not re-rendered ($(stat -c %s "$d/int/$f2") bytes, $(png_size "$d/int/$f2")); "
    done
    check_no_tmp "$d/int"
    check_files "$d/int" "${names[@]}"
    report "4.4 --resume re-renders a half-truncated ($trunc), an empty ($empty) and a 64x48 ($wrong) output, and only those"
}

# ---- 5. --video -----------------------------------------------------------
case_video() {
    local d=$TMP/c5 k names=()
    mkdir -p "$d"
    for ((k = 0; k < 48; k++)); do names+=("$(printf 'orbit_%04d.png' "$k")"); done
    if [ "$HAVE_FFMPEG" = 1 ]; then
        local t0
        t0=$(now_ms)
        tess render -q -j 2 -o "$d/out" --video "$d/out/orbit.mp4" --fps 24 scenes/orbit.xml
        check_status 0
        check_files "$d/out" "${names[@]}" orbit.mp4
        check_no_tmp "$d/out"
        # as any successful render without a terminal: nothing on stderr (no ffmpeg chatter)
        [ -s "$ERR" ] && WHY+="wrote to stderr: $(oneline "$ERR"); "
        [ "$(png_size "$d/out/orbit_0000.png")" = 320x240 ] || WHY+="orbit_0000.png is $(png_size "$d/out/orbit_0000.png"); "
        report "5.1 render scenes/orbit.xml --video orbit.mp4 --fps 24: 48 PNGs and the video, nothing else, silent ($(since "$t0") s)"

        video_info "$d/out/orbit.mp4"
        [ "$V_FRAMES" = 48 ] || WHY+="$V_FRAMES frames, expected 48; "
        awk -v t="$V_DUR" 'BEGIN { exit !(t >= 1.95 && t <= 2.05) }' || WHY+="duration '$V_DUR' s, expected 2; "
        case "$V_RATE" in 24/1 | 24) ;; *) WHY+="frame rate '$V_RATE', expected 24; " ;; esac
        [ "$V_W" = 320 ] && [ "$V_H" = 240 ] || WHY+="${V_W}x${V_H}, expected 320x240; "
        [ "$V_CODEC" = h264 ] || WHY+="codec '$V_CODEC', expected h264; "
        report "5.2 the video: $V_FRAMES frames, ${V_DUR} s, $V_RATE fps, ${V_W}x${V_H}, $V_CODEC"

        # In order: video frame k looks most like orbit_k among the probes.
        local probes="0 12 24 36 47" j bestj best
        # shellcheck disable=SC2086  # a list of numbers
        extract_frames "$d/out/orbit.mp4" "$d/v" $probes
        local table=""
        for k in $probes; do
            best="" bestj=""
            for j in $probes; do
                [ -f "$d/v/v$k.png" ] || continue
                imgdiff "$d/v/v$k.png" "$d/out/$(printf 'orbit_%04d.png' "$j")" || continue
                [ "$j" = "$k" ] && table+="${table:+, }$k: $PSNR dB"
                if [ -z "$best" ] || ! ge "$best" "$PSNR"; then best=$PSNR bestj=$j; fi
            done
            [ "$bestj" = "$k" ] || WHY+="video frame $k looks most like orbit_$(printf '%04d' "${bestj:-0}") ($best dB); "
            [ "$bestj" = "$k" ] && ! ge "$best" 30 && WHY+="video frame $k: $best dB < 30 against its PNG; "
        done
        report "5.3 video frames 0 12 24 36 47 are the PNGs of those frames, in order ($table)"

        stat_of "$d/out" "${names[@]}" >"$d/before.txt"
        t0=$(now_ms)
        mkdir -p "$d/again"
        tess render -q --resume -j 2 -o "$d/out" --video "$d/again/orbit2.mp4" --fps 12 scenes/orbit.xml
        check_status 0
        stat_of "$d/out" "${names[@]}" >"$d/after.txt"
        cmp -s "$d/before.txt" "$d/after.txt" || WHY+="frames were rewritten; "
        video_info "$d/again/orbit2.mp4"
        [ "$V_FRAMES" = 48 ] || WHY+="$V_FRAMES frames, expected 48; "
        awk -v t="$V_DUR" 'BEGIN { exit !(t >= 3.9 && t <= 4.1) }' || WHY+="duration '$V_DUR' s, expected 4; "
        check_no_tmp "$d/again"
        report "5.4 --resume --video --fps 12 on a finished folder: no frame rewritten, a 48-frame 4 s video ($(since "$t0") s)"
    else
        skip "5.1-5.4 --video with ffmpeg" "ffmpeg is not on PATH"
    fi

    # Without ffmpeg: exit 2 at once, one line, nothing rendered.
    local t0 el
    t0=$(now_ms)
    (
        ulimit -c 0
        exec timeout -k 2 "$T_RENDER" env -i PATH=/nonexistent "$BIN" render -q -o "$d/noff" \
            --video "$d/noff/orbit.mp4" --fps 24 "$PWD/scenes/orbit.xml"
    ) >"$OUT" 2>"$ERR" </dev/null
    RC=$?
    el=$(($(now_ms) - t0))
    check_status 2
    check_one_line ffmpeg
    [ -e "$d/noff" ] && WHY+="made $d/noff or wrote in it (it rendered first?); "
    report "5.5 env -i PATH=/nonexistent: exit 2 in $el ms, one line naming ffmpeg, nothing made or rendered"

    mkdir -p "$d/path"
    ln -s "$BIN" "$d/path/tessera"
    local tool
    for tool in sh bash ls cat env sed; do
        [ -n "$(command -v "$tool")" ] && ln -s "$(command -v "$tool")" "$d/path/$tool"
    done
    t0=$(now_ms)
    (
        ulimit -c 0
        cd "$d" || exit 99
        PATH=$d/path exec "$(command -v timeout)" -k 2 "$T_RENDER" tessera render -q -o noff2 \
            --video noff2/orbit.mp4 "$OLDPWD/scenes/orbit.xml"
    ) >"$OUT" 2>"$ERR" </dev/null
    RC=$?
    el=$(($(now_ms) - t0))
    check_status 2
    check_one_line ffmpeg
    [ -e "$d/noff2" ] && WHY+="made $d/noff2 or wrote in it (it rendered first?); "
    report "5.6 PATH holding only tessera and basic tools: exit 2 in $el ms, one line naming ffmpeg, nothing made or rendered"
}

# ---- 6. <CameraPath> ------------------------------------------------------
# bad_path NAME WANT_LINE_REGEX SUBSTRING SED_ARGS...: a variant of
# anim_path.xml must exit 2 with one line "FILE:LINE: …SUBSTRING…", writing nothing.
bad_path() {
    local name=$1 lines=$2 sub=$3 d=$TMP/c6/bad
    shift 3
    mkdir -p "$d"
    sed "$@" tests/data/anim_path.xml >"$d/$name.xml"
    cmp -s tests/data/anim_path.xml "$d/$name.xml" && WHY+="the edit changed nothing; "
    tess render -q -o "$d/out_$name" "$d/$name.xml"
    check_status 2
    check_one_line "$sub"
    grep -Eq -- "$d/$name.xml:($lines):" "$ERR" || WHY+="stderr lacks '$name.xml:LINE:' with LINE in ($lines): $(oneline "$ERR"); "
    [ -e "$d/out_$name" ] && [ -n "$(ls -A "$d/out_$name")" ] && WHY+="files written: $(find "$d/out_$name" -mindepth 1 | head -3 | tr '\n' ' '); "
    report "6.bad $name: exit 2, one line $name.xml:LINE (${lines//|/ or }) '$sub', nothing written"
}
lineof() {
    grep -nF -- "$1" tests/data/anim_path.xml | head -n1 | cut -d: -f1
}
case_camera_path() {
    local d=$TMP/c6 k names=()
    mkdir -p "$d"
    for k in 0 1 2 3 4 5 6 7 8; do names+=("anim_path_$k.png"); done
    tess render -q -j 2 -o "$d/path" tests/data/anim_path.xml
    check_status 0
    check_files "$d/path" "${names[@]}"
    check_no_tmp "$d/path"
    report "6.1 anim_path.xml renders exactly 9 images anim_path_0.png … anim_path_8.png"

    tess render -q -j 2 -o "$d/key4" tests/data/anim_path_key4.xml
    check_status 0
    check_files "$d/key4" anim_path_key4.png
    if ! cmp -s "$d/key4/anim_path_key4.png" "$d/path/anim_path_4.png"; then
        WHY+="anim_path_4.png differs from the lookAt camera's image"
        imgdiff "$d/key4/anim_path_key4.png" "$d/path/anim_path_4.png" && WHY+=" ($DIFF)"
        WHY+="; "
    fi
    report "6.2 the key at frame 4 lands exactly: anim_path_4.png is byte-identical to the lookAt camera of anim_path_key4.xml"

    for k in 1 2 3 5 6 7; do
        cmp -s "$d/path/anim_path_$k.png" "$d/path/anim_path_$((k - 1)).png" && WHY+="frame $k equals frame $((k - 1)); "
        cmp -s "$d/path/anim_path_$k.png" "$d/path/anim_path_$((k + 1)).png" && WHY+="frame $k equals frame $((k + 1)); "
    done
    report "6.3 frames 1-3 and 5-7 (between keys) differ from both neighbours"

    # linear: the same images at the keys, others between them.
    sed 's|interpolation="catmull-rom"|interpolation="linear"|' tests/data/anim_path.xml >"$d/linear.xml"
    tess render -q -j 2 -o "$d/linear" "$d/linear.xml"
    check_status 0
    check_files "$d/linear" "${names[@]}"
    check_same "$d/path" "$d/linear" anim_path_0.png anim_path_4.png anim_path_8.png
    local ndiff=0
    for k in 1 2 3 5 6 7; do
        cmp -s "$d/path/anim_path_$k.png" "$d/linear/anim_path_$k.png" || ndiff=$((ndiff + 1))
    done
    [ "$ndiff" -ge 4 ] || WHY+="only $ndiff of the 6 in-between frames differ from Catmull-Rom's; "
    report "6.4 interpolation=\"linear\": frames 0, 4, 8 identical to Catmull-Rom's, $ndiff of 6 in-between frames differ"

    # Before the first key and after the last: the nearest key's camera.
    sed -e 's|<Key frame="0">|<Key frame="2">|' -e 's|<Key frame="8">|<Key frame="6">|' \
        -e 's|<ImageName>anim_path_%d.png|<ImageName>hold_%03d.png|' tests/data/anim_path.xml >"$d/hold.xml"
    tess render -q -j 2 -o "$d/hold" "$d/hold.xml"
    check_status 0
    local hn=()
    for k in 0 1 2 3 4 5 6 7 8; do hn+=("hold_00$k.png"); done
    check_files "$d/hold" "${hn[@]}"
    for k in 0 1; do cmp -s "$d/hold/hold_00$k.png" "$d/hold/hold_002.png" || WHY+="frame $k differs from the first key's (2); "; done
    for k in 7 8; do cmp -s "$d/hold/hold_00$k.png" "$d/hold/hold_006.png" || WHY+="frame $k differs from the last key's (6); "; done
    cmp -s "$d/hold/hold_004.png" "$d/path/anim_path_4.png" || WHY+="frame 4 differs from anim_path_4.png; "
    cmp -s "$d/hold/hold_002.png" "$d/hold/hold_003.png" && WHY+="frame 3 equals frame 2; "
    report "6.5 keys at 2, 4, 6: frames 0-1 hold the first key, 7-8 the last; %03d names hold_000.png … hold_008.png"

    sed -e 's|<ImageName>anim_path_%d.png|<ImageName>pct%%_%2d.png|' tests/data/anim_path.xml >"$d/pct.xml"
    tess render -q -o "$d/pct" "$d/pct.xml"
    check_status 0
    hn=()
    for k in 0 1 2 3 4 5 6 7 8; do hn+=("pct%_ $k.png"); done
    check_files "$d/pct" "${hn[@]}"
    report "6.6 ImageName 'pct%%_%2d.png': '%%' is a literal %, %2d pads with spaces"

    local ln_name ln_path ln_k0 ln_k4 ln_k8 ln_end
    ln_name=$(lineof '<ImageName>anim_path_%d.png')
    ln_path=$(lineof '<CameraPath ')
    ln_k0=$(lineof '<Key frame="0">')
    ln_k4=$(lineof '<Key frame="4">')
    ln_k8=$(lineof '<Key frame="8">')
    ln_end=$(lineof '</CameraPath>')
    bad_path no_conversion "$ln_name" ImageName -e 's|anim_path_%d.png|anim_path.png|'
    bad_path two_conversions "$ln_name" ImageName -e 's|anim_path_%d.png|anim_%d_path_%d.png|'
    bad_path conversion_s "$ln_name" ImageName -e 's|anim_path_%d.png|anim_path_%s.png|'
    bad_path width_10 "$ln_name" ImageName -e 's|anim_path_%d.png|anim_path_%010d.png|'
    bad_path key_past_end "$ln_k8" 9 -e 's|<Key frame="8">|<Key frame="9">|'
    bad_path key_negative "$ln_k0" -1 -e 's|<Key frame="0">|<Key frame="-1">|'
    bad_path keys_out_of_order "$ln_k4|$ln_k8" Key -e "${ln_k4}s|frame=\"4\"|frame=\"8\"|" -e "${ln_k8}s|frame=\"8\"|frame=\"4\"|"
    bad_path keys_same_frame "$ln_k0|$ln_k4" Key -e 's|<Key frame="4">|<Key frame="0">|'
    bad_path no_key "$ln_path" Key -e "${ln_k0},$((ln_end - 1))d"
    bad_path frames_0 "$ln_path" frames -e 's|frames="9"|frames="0"|'
    bad_path frames_missing "$ln_path" frames -e 's|frames="9" ||'
    bad_path frames_100001 "$ln_path" frames -e 's|frames="9"|frames="100001"|'
    bad_path frames_not_integer "$ln_path" frames -e 's|frames="9"|frames="9x"|'
    bad_path interpolation_unknown "$ln_path" cubic -e 's|catmull-rom|cubic|'
    bad_path no_lens "$ln_path" FovY -e '/<FovY>45<\/FovY>/d'
    bad_path key_without_position "$ln_k0|$((ln_k0 + 1))" Position -e "$((ln_k0 + 1))s|.*<Position>.*|                <Gaze>0 0 0</Gaze>|"
    bad_path imagename_slash "$ln_name" ImageName -e 's|anim_path_%d.png|sub/anim_%d.png|'
    bad_path collides_with_camera "$((ln_end + 1))" anim_path_3.png -e "${ln_end}a\\
        <Camera id=\"2\" type=\"lookAt\"><Position>0 1 5</Position><GazePoint>0 0 0</GazePoint><Up>0 1 0</Up><FovY>45</FovY><NearDistance>1</NearDistance><ImageResolution>96 72</ImageResolution><ImageName>anim_path_3.png</ImageName></Camera>"
}

run_case 0 "tessera-imgdiff output" case_imgdiff
run_case 1 "reference videos (david sequences)" case_reference_videos
run_case 2 "sequence == frames rendered alone" case_sequence
run_case 3 "natural order, directories and globs" case_natural_order
run_case 4 "--resume after SIGKILL" case_resume
run_case 5 "--video" case_video
run_case 6 "<CameraPath>" case_camera_path

echo
if [ ${#PSNR_TABLE[@]} -gt 0 ]; then
    echo "PSNR against the reference videos (frame k of the sequence vs video frame k):"
    printf '  %s\n' "${PSNR_TABLE[@]}"
fi
echo "cases:"
printf '  %s\n' "${CASE_SUMMARY[@]}"
echo "e2e_anim: $npass passed, $nfail failed, $nskip skipped in $(since "$T_BEGIN") s"
if [ "$nfail" -ne 0 ]; then
    printf '  failed: %s\n' "${failed[@]}"
    exit 1
fi
exit 0

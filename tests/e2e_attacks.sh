#!/usr/bin/env bash
# tests/e2e_attacks.sh: the farm attacked as a hostile user and a hostile peer would,
# end to end (real tessera processes over TCP on 127.0.0.1, tests/evil_peer, real
# files and filesystems). Each case is one way the farm once broke; its number is the
# item of the attack report it answers (docs/RELIABILITY.md, "Attacks"). Every image
# a case writes is compared byte for byte with `tessera render -q -j 2` of its scene.
#
#   2. a small disk: a 60-frame animation (320x240) into a tmpfs this script mounts,
#      sized to the frames' PNG bytes plus 4 MiB: every frame is written, identical,
#      and no journal is left (the journal holds what a restart needs, not every
#      frame's tiles). Then a tmpfs half the PNG bytes: the job stops at the first
#      image that cannot be written, in at most two lines that say "No space left
#      on device", leaves no temporary, and every image it wrote is whole; grown
#      (remount), the same command with --resume writes the rest, identical.
#      Skipped, with a note, where this script cannot mount (not root).
#   4. a peer that completes a plain ZMTP handshake, sends 200 small frames, a ZMTP
#      PING and 20 more frames, then resets the connection (evil_peer pingreset),
#      40 times while a job waits for workers: the coordinator stays up (libzmq 4.3.4
#      aborted it, "Assertion failed: !_io_error"), an honest worker then renders the
#      job, identical, and the --stats figure io_errors_held shows that the guard
#      (proto/ioguard.h) held the resets back.
#
# Run from the repository root; TESSERA_BIN, TESSERA_BINDIR and TESSERA_OUT as for
# tests/e2e_faults.sh, TESSERA_ATTACK_CASES (e.g. "2 4") to run only those cases,
# TESSERA_TEST_KEEP=1 to keep every log. Every bound is multiplied by 5 for a sanitizer
# build. Prints one ok/FAIL line per case and a summary; exits 1 if any case failed.
# shellcheck disable=SC2317  # functions reached through run_case "$fn"
set -u

BINDIR=${TESSERA_BINDIR:-bin}
BIN=${TESSERA_BIN:-$BINDIR/tessera}
OUTV=${TESSERA_OUT:-build/release}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_attacks: no tessera binary at '${TESSERA_BIN:-$BINDIR/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
PEER="$OUTV/tests/evil_peer"
if [ ! -x "$PEER" ]; then
    echo "e2e_attacks: no evil peer at '$PEER' (make tests, or set TESSERA_OUT)"
    exit 1
fi
PEER="$(cd "$(dirname "$PEER")" && pwd)/$(basename "$PEER")"
if [ ! -f scenes/orbit.xml ] || [ ! -f scenes/meshes/knot.ply ]; then
    echo "e2e_attacks: run me from the repository root after make (scenes/orbit.xml, scenes/meshes)"
    exit 1
fi
if ! command -v python3 >/dev/null 2>&1; then
    echo "e2e_attacks: python3 is needed to read --stats"
    exit 1
fi
ROOT=$PWD

SCALE=1
if grep -qa '__asan_init' "$BIN" 2>/dev/null; then
    SCALE=5
fi
T_REF=$((90 * SCALE))   # one reference `tessera render`
T_JOB=$((60 * SCALE))   # one coordinator job
T_PEER=$((40 * SCALE))  # an evil peer's run
T_STOP=$((5 * SCALE))   # a worker's exit after SIGTERM

PROCS_NAME=e2e_attacks
PROCS_CASES=${TESSERA_ATTACK_CASES:-}
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"

# ---- scenes ---------------------------------------------------------------
# ANIM: orbit.xml with 60 frames (320x240); OK: tests/data/ok_scene.xml. PLY paths absolute.
SC="$TMP/scenes"
mkdir -p "$SC"
sed -e 's|frames="48"|frames="60"|' -e 's|<ImageName>orbit_%04d.png</ImageName>|<ImageName>attack_%04d.png</ImageName>|' \
    -e "s|plyFile=\"meshes/|plyFile=\"$ROOT/scenes/meshes/|g" scenes/orbit.xml >"$SC/anim.xml"
if ! grep -q 'frames="60"' "$SC/anim.xml" || ! grep -q '<ImageName>attack_' "$SC/anim.xml"; then
    echo "note: anim.xml: scenes/orbit.xml changed; the generated job may be wrong"
fi
OKSCENE="$ROOT/tests/data/ok_scene.xml"

echo "== reference: tessera render -q -j 2 of the generated scenes ($BIN, time scale x$SCALE)"
REF="$TMP/ref"
CD="$TMP/refcase"
mkdir -p "$CD"
WHY=""
t0=$(now_ms)
for s in anim ok; do
    scene="$SC/$s.xml"
    [ "$s" = ok ] && scene=$OKSCENE
    start_proc "render_$s" "$BIN" render -q -j 2 -o "$REF/$s" "$scene"
    if ! wait_pid "$SPID" "$T_REF"; then
        WHY+="render of $s did not finish within $T_REF s; "
        kill_hard "$SPID"
    elif [ "$RC" -ne 0 ]; then
        WHY+="render of $s: exit status $RC (stderr: $(oneline "$CD/render_$s.err")); "
    fi
done
for s in anim:60 ok:2; do
    n=$(find "$REF/${s%%:*}" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l)
    [ "$n" -eq "${s#*:}" ] || WHY+="render of ${s%%:*} wrote $n images, expected ${s#*:}; "
done
check_sanitizers "$CD"
report "reference renders (60 + 2 images) [$(since "$t0") s]"
if [ -n "$WHY" ]; then
    echo "e2e_attacks: no reference images, nothing to compare with"
    exit 1
fi

# ---- 2. a small disk --------------------------------------------------------
MOUNTED=()
unmount_all() {
    local m
    for m in "${MOUNTED[@]}"; do
        umount "$m" 2>/dev/null
    done
    MOUNTED=()
}

# small_fs DIR KIB: a tmpfs of KIB KiB at DIR; fails (quietly) where mounting is not allowed.
small_fs() {
    mkdir -p "$1" && mount -t tmpfs -o "size=${2}k,mode=0755" tessera-test "$1" 2>/dev/null || return 1
    MOUNTED+=("$1")
}

case_small_disk() {
    local png_kb fs_kb n lines
    png_kb=$(($(du -sk "$REF/anim" | cut -f1) + 1))
    fs_kb=$((png_kb + 4096))
    if ! small_fs "$CD/disk" "$fs_kb"; then
        INFO="skipped: cannot mount a tmpfs here (needs root)"
        echo "skip: 2. small disk: cannot mount a tmpfs here (needs root)"
        return
    fi
    # 1. room for the images and little more: every frame written
    start_proc render_fits "$BIN" render -q -j 2 -o "$CD/disk/out" "$SC/anim.xml"
    if ! wait_pid "$SPID" "$T_JOB"; then
        WHY+="render into ${fs_kb} KiB did not finish within $T_JOB s; "
        kill_hard "$SPID"
    elif [ "$RC" -ne 0 ]; then
        WHY+="render into ${fs_kb} KiB: exit $RC (stderr: $(oneline "$CD/render_fits.err")); "
    fi
    check_same "$CD/disk/out" "$REF/anim"
    local fit=$NSAME
    unmount_all
    # 2. room for half the images: stop at the first that cannot be written, then resume
    fs_kb=$((png_kb / 2))
    small_fs "$CD/half" "$fs_kb" || WHY+="cannot mount a second tmpfs; "
    start_proc render_full "$BIN" render -q -j 2 -o "$CD/half/out" "$SC/anim.xml"
    if ! wait_pid "$SPID" "$T_JOB"; then
        WHY+="render into ${fs_kb} KiB did not stop within $T_JOB s; "
        kill_hard "$SPID"
    elif [ "$RC" -ne 1 ]; then
        WHY+="render into ${fs_kb} KiB: exit $RC, expected 1; "
    fi
    lines=$(wc -l <"$CD/render_full.err")
    grep -q 'No space left on device' "$CD/render_full.err" ||
        WHY+="no 'No space left on device' in: $(oneline "$CD/render_full.err"); "
    [ "$lines" -le 2 ] || WHY+="$lines lines on stderr, expected at most 2: $(oneline "$CD/render_full.err"); "
    n=0
    local f
    for f in "$CD/half/out"/*; do
        [ -e "$f" ] || continue
        case "$(basename "$f")" in
        attack_*.png)
            n=$((n + 1))
            cmp -s "$f" "$REF/anim/$(basename "$f")" || WHY+="$(basename "$f") differs from render; "
            ;;
        .tessera-journal) ;;
        *) WHY+="left $(basename "$f") behind; " ;;
        esac
    done
    [ "$n" -lt 60 ] || WHY+="all 60 images were written into half their size; "
    local written=$n
    cp "$CD/render_full.err" "$CD/full_stopped.err"
    mount -o remount,size=$((png_kb * 2 + 4096))k "$CD/half" 2>/dev/null || WHY+="cannot grow the tmpfs; "
    start_proc render_resume "$BIN" render -q -j 2 --resume -o "$CD/half/out" "$SC/anim.xml"
    if ! wait_pid "$SPID" "$T_JOB"; then
        WHY+="resume did not finish within $T_JOB s; "
        kill_hard "$SPID"
    elif [ "$RC" -ne 0 ]; then
        WHY+="resume: exit $RC (stderr: $(oneline "$CD/render_resume.err")); "
    fi
    check_same "$CD/half/out" "$REF/anim"
    unmount_all
    INFO="${fit}/60 written into PNG + 4 MiB; $written/60 into half, stopped in $lines lines; resumed: $NSAME/60 identical"
}

# ---- 4. PING then reset -------------------------------------------------------
case_ping_reset() {
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --stats "$CD/stats.json" -q "$OKSCENE"
    local coord=$SPID
    wait_listen "$T_JOB" || WHY+="the coordinator did not listen on $PORT; "
    start_proc peer "$PEER" "$EP" pingreset=40
    if ! wait_pid "$SPID" "$T_PEER"; then
        WHY+="evil_peer did not finish within $T_PEER s; "
        kill_hard "$SPID"
    fi
    if ! alive "$coord"; then
        wait_pid "$coord" 1
        WHY+="the coordinator died (status $RC): $(oneline "$CD/coord.err"); "
        return
    fi
    start_worker w1 -j 2
    coord_finish "$coord" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/ok"
    read_farm "$CD/stats.json" || return
    farm_is io_errors_held -ge 1
    INFO="$(grep -o 'pingreset: [0-9]*' "$CD/peer.out") connections; io_errors_held $(fs io_errors_held)"
}

trap 'unmount_all; cleanup' EXIT
echo "== attacks over tcp://127.0.0.1 ($(nproc 2>/dev/null || echo ?) cores, time scale x$SCALE, peer $PEER)"
run_case "2. a small disk: every frame fits beside the journal; on a full one the job stops at the first failed write, then resumes" case_small_disk
run_case "4. ZMTP PING then a TCP reset, 40 times: the coordinator stays up and the job ends, identical" case_ping_reset
procs_summary

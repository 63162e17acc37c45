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
#      Then a folder removed under a running job: it stops at the first image it cannot
#      write, in one line, instead of failing every frame.
#   3. 4,100 short connections each saying HELLO once (evil_peer hellostorm), then an
#      honest worker: it gets in (the storm's sessions never said another word and make
#      room: sessions_evicted), and the job finishes, identical.
#   4. a peer that completes a plain ZMTP handshake, sends 200 small frames, a ZMTP
#      PING and 20 more frames, then resets the connection (evil_peer pingreset),
#      40 times while a job waits for workers: the coordinator stays up (libzmq 4.3.4
#      aborted it, "Assertion failed: !_io_error"), an honest worker then renders the
#      job, identical, and the --stats figure io_errors_held shows that the guard
#      (proto/ioguard.h) held the resets back.
#   5. tiles held and not rendered: (a) the only worker's render thread frozen (ptrace,
#      tests/freeze_thread; its loop goes on heartbeating) mid-job with --timeout-ms
#      2000: the lease it holds is overdue and issued again, the job finishes, identical,
#      leases_overdue >= 1 (skipped, with a note, without ptrace); (b) evil_peer hoard
#      (HELLO with 4096 threads, CREDIT 600, heartbeats only) joined first, then an
#      honest worker: the hoarder holds a few tiles, not 600, they go out again, and the
#      job finishes, identical.
#   6. a worker with 512 render threads on a job of 2-pixel tiles (19,200 tiles): its
#      first credit (1024) is more than a send queue holds; the coordinator waits for
#      room instead of dropping it, the worker queues RESULTs instead of losing them,
#      and the job finishes, identical, every tile accepted once.
#   8b. 200 CURVE clients with keys of their own (evil_peer strangers) against a
#      coordinator with --key and --allow: every one refused, and said in at most
#      SECURITY_LOG_BURST + 1 lines (a summary), not 200; an allowed worker renders.
#   7. a 3 KB scene asking for 100,000 frames of 16384 x 16384 is refused at once (exit
#      2, one line, nothing written) under a 4 GiB address-space limit; 100,000 frames of
#      1920 x 1080 (816 million tiles at --tile 16) start at once and are stopped by
#      SIGTERM after the first frame is written: exit 1, one line saying what was done,
#      --status "finished": false, "stopped": true, and the coordinator's memory stays
#      under 600 MiB (the tiles of the frames in work only).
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
FREEZE="$OUTV/tests/freeze_thread"
[ -x "$FREEZE" ] && FREEZE="$(cd "$(dirname "$FREEZE")" && pwd)/$(basename "$FREEZE")"

PROCS_NAME=e2e_attacks
PROCS_CASES=${TESSERA_ATTACK_CASES:-}
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"

# ---- scenes ---------------------------------------------------------------
# ANIM: orbit.xml with 60 frames (320x240), PLY paths absolute; STILL: scenes/quick.xml
# (320x240: 19,200 tiles of 2 pixels); OK: tests/data/ok_scene.xml.
SC="$TMP/scenes"
mkdir -p "$SC"
sed -e 's|frames="48"|frames="60"|' -e 's|<ImageName>orbit_%04d.png</ImageName>|<ImageName>attack_%04d.png</ImageName>|' \
    -e "s|plyFile=\"meshes/|plyFile=\"$ROOT/scenes/meshes/|g" scenes/orbit.xml >"$SC/anim.xml"
if ! grep -q 'frames="60"' "$SC/anim.xml" || ! grep -q '<ImageName>attack_' "$SC/anim.xml"; then
    echo "note: anim.xml: scenes/orbit.xml changed; the generated job may be wrong"
fi
sed -e 's|<ImageName>quick.png</ImageName>|<ImageName>still.png</ImageName>|' scenes/quick.xml >"$SC/still.xml"
grep -q '<ImageResolution>320 240<' "$SC/still.xml" || echo "note: still.xml: scenes/quick.xml is no longer 320x240"
OKSCENE="$ROOT/tests/data/ok_scene.xml"

echo "== reference: tessera render -q -j 2 of the generated scenes ($BIN, time scale x$SCALE)"
REF="$TMP/ref"
CD="$TMP/refcase"
mkdir -p "$CD"
WHY=""
t0=$(now_ms)
for s in anim still ok; do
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
for s in anim:60 still:1 ok:2; do
    n=$(find "$REF/${s%%:*}" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l)
    [ "$n" -eq "${s#*:}" ] || WHY+="render of ${s%%:*} wrote $n images, expected ${s#*:}; "
done
check_sanitizers "$CD"
report "reference renders (60 + 1 + 2 images) [$(since "$t0") s]"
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
    local resumed=$NSAME
    unmount_all
    # 3. the folder removed under the running job. The render is stopped (SIGSTOP) while
    # the folder goes, so that no image is written into it between rm's unlinks and its
    # rmdir; the job has 6,000 frames, so most of it is still to come when it resumes.
    sed -e 's|frames="60"|frames="6000"|' "$SC/anim.xml" >"$SC/gone.xml"
    start_proc render_gone "$BIN" render -q -j 2 -o "$CD/gone" --status "$CD/gone_status.json" "$SC/gone.xml"
    local r=$SPID
    wait_status "$CD/gone_status.json" "$r" "$T_JOB" '[ "$ST_IMAGES_DONE" -ge 1 ]' ||
        WHY+="(setup) no image written before the folder was to go; "
    kill -STOP "$r" 2>/dev/null
    rm -rf "$CD/gone" || WHY+="(setup) could not remove the output folder; "
    kill -CONT "$r" 2>/dev/null
    if ! wait_pid "$r" "$T_JOB"; then
        WHY+="render into a removed folder did not stop within $T_JOB s; "
        kill_hard "$r"
    elif [ "$RC" -ne 1 ]; then
        WHY+="render into a removed folder: exit $RC, expected 1; "
    fi
    local gone_lines
    gone_lines=$(wc -l <"$CD/render_gone.err")
    [ "$gone_lines" -le 2 ] && grep -q 'stopping the job' "$CD/render_gone.err" ||
        WHY+="$gone_lines lines on stderr for a removed folder: $(oneline "$CD/render_gone.err"); "
    INFO="${fit}/60 written into PNG + 4 MiB; $written/60 into half, stopped in $lines lines; resumed: $resumed/60 identical; folder removed: $gone_lines line"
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


# ---- 3. a storm of HELLOs ----------------------------------------------------
case_hello_storm() {
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --stats "$CD/stats.json" -q "$OKSCENE"
    local coord=$SPID
    wait_listen "$T_JOB" || WHY+="the coordinator did not listen on $PORT; "
    start_proc storm "$PEER" "$EP" hellostorm=4100
    if ! wait_pid "$SPID" "$T_PEER"; then
        WHY+="evil_peer did not finish within $T_PEER s; "
        kill_hard "$SPID"
    fi
    start_worker w1 -j 2
    coord_finish "$coord" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/ok"
    read_farm "$CD/stats.json" || return
    farm_is sessions_evicted -ge 1
    INFO="$(grep -o 'hellostorm: [0-9]*' "$CD/storm.out") HELLOs; sessions $(fs sessions), evicted $(fs sessions_evicted)"
}

# ---- 5. tiles held and not rendered -------------------------------------------------
case_frozen_thread() {
    if [ ! -x "$FREEZE" ]; then
        WHY+="no $FREEZE (make tests); "
        return
    fi
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --stats "$CD/stats.json" \
        --status "$CD/status.json" --heartbeat-ms 200 --timeout-ms 2000 -q "$SC/anim.xml"
    local coord=$SPID
    start_worker w1 -j 2
    local w=$SPID tid="" t
    wait_status "$CD/status.json" "$coord" "$T_JOB" '[ "$ST_IMAGES_DONE" -ge 2 ]' ||
        WHY+="(setup) the job did not get going; "
    for t in /proc/"$w"/task/*; do
        [ "$(cat "$t/comm" 2>/dev/null)" = tessera-render ] && tid=${t##*/} && break
    done
    if [ -z "$tid" ]; then
        WHY+="(setup) no render thread found in the worker; "
        return
    fi
    start_proc freeze "$FREEZE" "$tid" 120000
    local f=$SPID i
    for i in $(seq 100); do
        grep -q frozen "$CD/freeze.out" && break
        alive "$f" || break
        sleep 0.02
    done
    if ! grep -q frozen "$CD/freeze.out"; then
        wait_pid "$f" 5
        if [ "$RC" = 77 ]; then
            echo "note: 5a: skipped: ptrace is not allowed here ($(oneline "$CD/freeze.err"))"
            INFO="skipped: no ptrace"
        else
            WHY+="(setup) the render thread was not frozen: $(oneline "$CD/freeze.err"); "
        fi
        return
    fi
    coord_finish "$coord" coord 0 "$T_JOB"
    kill_hard "$f" # the thread runs on (ptrace detaches with its tracer)
    check_same "$CD/out" "$REF/anim"
    read_farm "$CD/stats.json" || return
    farm_is leases_overdue -ge 1
    INFO="render thread $tid frozen; leases overdue $(fs leases_overdue), tiles requeued $(fs tiles_requeued)"
}

case_hoarder() {
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --stats "$CD/stats.json" \
        --status "$CD/status.json" --heartbeat-ms 200 --timeout-ms 2000 -q -v "$SC/anim.xml"
    local coord=$SPID
    wait_listen "$T_JOB" || WHY+="the coordinator did not listen on $PORT; "
    start_proc hoard "$PEER" "$EP" hoard
    local h=$SPID i
    for i in $(seq 200); do # the hoarder has its first tiles
        grep -q 'evil-hoard joined' "$CD/coord.err" && break
        sleep 0.02
    done
    start_worker w1 -j 2
    coord_finish "$coord" coord 0 "$T_JOB"
    wait_pid "$h" 10 || kill_hard "$h"
    check_same "$CD/out" "$REF/anim"
    local held
    held=$(grep -o 'held [0-9]* tiles' "$CD/hoard.out" | grep -o '[0-9]*')
    [ -n "$held" ] && [ "$held" -le 64 ] || WHY+="the hoarder held ${held:-?} tiles; "
    read_farm "$CD/stats.json" || return
    farm_is leases_overdue -ge 1
    INFO="the hoarder held ${held:-?} tiles (credit 600, 4096 threads claimed); leases overdue $(fs leases_overdue)"
}

# ---- 6. 512 render threads, 2-pixel tiles ----------------------------------------------
case_many_threads() {
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --stats "$CD/stats.json" \
        --tile 2 -q -v "$SC/still.xml"
    local coord=$SPID
    start_worker w1 -j 512
    coord_finish "$coord" coord 0 "$((2 * T_JOB))"
    check_same "$CD/out" "$REF/still"
    grep -q 'cannot be reached' "$CD/coord.err" && WHY+="the worker was dropped: $(grep -m1 'cannot be reached' "$CD/coord.err"); "
    read_farm "$CD/stats.json" || return
    farm_is tiles_total -eq 19200
    local want=$(($(fs tiles_total) - $(fs tiles_restored)))
    farm_is tiles_rendered -eq "$want"
    INFO="19200 tiles in $(fs leases) leases, sessions $(fs sessions)"
}

# ---- 7. a job too large, and a long one ---------------------------------------------------
huge_path() { # huge_path FRAMES WIDTH HEIGHT NAME: orbit's camera path at that size
    sed -e "s|frames=\"48\"|frames=\"$1\"|" -e "s|<ImageResolution>320 240</ImageResolution>|<ImageResolution>$2 $3</ImageResolution>|" \
        -e "s|<ImageName>orbit_%04d.png</ImageName>|<ImageName>$4_%06d.png</ImageName>|" \
        -e "s|plyFile=\"meshes/|plyFile=\"$ROOT/scenes/meshes/|g" "$ROOT/scenes/orbit.xml"
}

case_huge_jobs() {
    huge_path 100000 16384 16384 huge >"$CD/huge.xml"
    huge_path 100000 1920 1080 long >"$CD/long.xml"
    grep -q 'frames="100000"' "$CD/huge.xml" || WHY+="(setup) orbit.xml changed: no frames to set; "
    local vmem="ulimit -v 4194304;"
    [ "$SCALE" = 1 ] || vmem="" # a sanitizer reserves terabytes of shadow address space
    start_proc huge bash -c "$vmem exec \"\$@\"" huge "$BIN" render -q -j 2 -o "$CD/huge_out" "$CD/huge.xml"
    if ! wait_pid "$SPID" "$T_JOB"; then
        WHY+="the huge job was not refused within $T_JOB s; "
        kill_hard "$SPID"
    elif [ "$RC" -ne 2 ]; then
        WHY+="the huge job: exit $RC, expected 2 ($(oneline "$CD/huge.err")); "
    fi
    [ "$(wc -l <"$CD/huge.err")" -eq 1 ] && grep -q 'huge.xml: the job would be too large' "$CD/huge.err" ||
        WHY+="the huge job's message: $(oneline "$CD/huge.err"); "
    [ -z "$(ls -A "$CD/huge_out" 2>/dev/null)" ] || WHY+="the huge job wrote files; "
    start_proc long bash -c "$vmem exec \"\$@\"" long "$BIN" coordinator --bind "$EP" -o "$CD/long_out" \
        --tile 16 --status "$CD/long_status.json" -q "$CD/long.xml"
    local c=$SPID
    start_worker w1 -j 2
    wait_status "$CD/long_status.json" "$c" "$((4 * T_JOB))" '[ "$ST_IMAGES_DONE" -ge 1 ]' ||
        WHY+="no frame of the long job was written; "
    local hwm
    hwm=$(awk '/^VmHWM:/ {print $2}' "/proc/$c/status" 2>/dev/null)
    kill -TERM "$c"
    if ! wait_pid "$c" "$T_JOB"; then
        WHY+="the long job did not stop on SIGTERM; "
        kill_hard "$c"
    elif [ "$RC" -ne 1 ]; then
        WHY+="the long job stopped with exit $RC, expected 1 ($(oneline "$CD/long.err")); "
    fi
    [ "$(wc -l <"$CD/long.err")" -eq 1 ] && grep -q 'stopped: .* of 816000000 tiles and [0-9]* of 100000 images done' "$CD/long.err" ||
        WHY+="the long job's stop line: $(oneline "$CD/long.err"); "
    read_status "$CD/long_status.json" && [ "$ST_FINISHED" = false ] && [ "$ST_STOPPED" = true ] ||
        WHY+="the status after SIGTERM: $(oneline "$CD/long_status.json"); "
    local max_kb=$((600 * 1024))
    [ "$SCALE" = 1 ] || max_kb=$((3 * 1024 * 1024))
    [ -n "$hwm" ] && [ "$hwm" -le "$max_kb" ] || WHY+="the coordinator's peak RSS was ${hwm:-?} KiB; "
    INFO="refused: $(cut -c1-60 "$CD/huge.err")...; long: peak RSS $((${hwm:-0} / 1024)) MiB, $(oneline "$CD/long.err" 120)"
}

# ---- 8b. a crowd of refused keys ----------------------------------------------------
case_strangers() {
    (cd "$CD" && "$BIN" keygen coord >/dev/null && "$BIN" keygen w1 >/dev/null) ||
        WHY+="(setup) keygen failed; "
    cp "$CD/w1.pub" "$CD/allow"
    start_proc coord "$BIN" coordinator --bind "$EP" --key "$CD/coord.key" --allow "$CD/allow" \
        -o "$CD/out" --stats "$CD/stats.json" -q "$OKSCENE"
    local coord=$SPID
    wait_listen "$T_JOB" || WHY+="the coordinator did not listen on $PORT; "
    start_proc strangers "$PEER" "$EP" "strangers=200:$CD/coord.pub"
    wait_pid "$SPID" "$T_PEER" || { WHY+="evil_peer did not finish; "; kill_hard "$SPID"; }
    start_worker w1 -j 2 --key "$CD/w1.key" --server-key "$CD/coord.pub"
    coord_finish "$coord" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/ok"
    local lines
    lines=$(grep -c 'refused' "$CD/coord.err")
    [ "$lines" -le 6 ] || WHY+="$lines lines about refusals for 200 refused keys; "
    read_farm "$CD/stats.json" || return
    farm_is auth_refused -ge 200
    INFO="$(fs auth_refused) refused, said in $lines lines"
}

trap 'unmount_all; cleanup' EXIT
echo "== attacks over tcp://127.0.0.1 ($(nproc 2>/dev/null || echo ?) cores, time scale x$SCALE, peer $PEER)"
run_case "2. a small disk: every frame fits beside the journal; on a full one the job stops at the first failed write, then resumes" case_small_disk
run_case "3. 4,100 HELLOs from short connections, then an honest worker: it gets in and the job ends, identical" case_hello_storm
run_case "4. ZMTP PING then a TCP reset, 40 times: the coordinator stays up and the job ends, identical" case_ping_reset
run_case "5. the only worker's render thread frozen mid-job: its lease is issued again, the job ends, identical" case_frozen_thread
run_case "5. a peer that claims 4096 threads, takes credit 600 and renders nothing: it holds a few tiles, the job ends" case_hoarder
run_case "6. a worker with 512 threads on 2-pixel tiles: no send dropped on either side, the job ends, identical" case_many_threads
run_case "8. 200 refused CURVE keys: refused in a few lines, not 200; the allowed worker renders, identical" case_strangers
run_case "7. 100,000 frames of 16384^2 refused at once; 100,000 of 1080p start at once, stop on SIGTERM, memory bounded" case_huge_jobs
procs_summary

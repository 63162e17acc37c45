#!/usr/bin/env bash
# tests/e2e_faults.sh: fault injection against a real farm (tessera coordinator and
# tessera worker processes over TCP on 127.0.0.1, and tests/evil_peer), end to end.
# Every image a farm writes is compared byte for byte (cmp) with `tessera render -q -j 2`
# of the same scene; the coordinator's --stats "farm" figures are read with python3.
#
#   1. SIGKILL x20: a 48-image job (orbit.xml at 400x300, --tile 32, liveness 200/1000 ms)
#      with two `-j 1` workers; 20 times, at random moments (sleeps of 0.1-0.6 s from a
#      printed seed, TESSERA_FAULTS_SEED to replay), one worker is SIGKILLed and a
#      replacement started; a job that ends first is run again into a new folder. Every
#      job: exit 0, every image identical, tiles_rendered == tiles_total, bounded.
#   2. SIGSTOP: one of two workers frozen for 2.5 x --timeout-ms, then SIGCONT: the job
#      finishes, identical, tiles_rendered == tiles_total, duplicates_differing == 0,
#      worker_faults == 0; the -v log says it "went silent" and "is back"; it keeps its
#      session (no new HELLO, sessions == 2); afterwards it alone renders a second job.
#   3. kill -9 of the coordinator mid-job (some images written, the journal present),
#      the same command again with --resume, the same workers: "resuming: K images
#      complete on disk, T tiles ..." with K >= 1 and T >= 1, the images written before
#      the kill untouched (inode, mtime), all identical, tiles_rendered == tiles_total -
#      tiles_restored, no journal and no temporary left.
#   4. hostile peers: one honest worker while evil_peer runs every coordinator mode but
#      fail= (three processes at once: duplicate | forged | garbage truncated giant
#      wrongtype flood): the coordinator stays up, exits 0, identical images, fault lines
#      and a blocklisting in its log, violations >= 1, duplicates_differing >= 1; its peak
#      RSS (VmHWM) is printed and bounded.
#   5. a tile failing everywhere: a scene with cameras 160 and 64 pixels wide; three
#      `evil_peer fail=160` at once and no honest worker, then (once they have said
#      goodbye) one honest worker: the 160-wide image fails in one line ("failed on 3
#      workers" or on every worker), the other is written and identical, exit 1.
#   6. keys: keygen (0600 .key, refuses to overwrite: exit 2), a coordinator with --key
#      and an allow-list holding w1 only; a worker without keys, w2, and w1 with the wrong
#      --server-key each exit 1 in bounded time with one line saying why and get no tile;
#      the coordinator logs the refusal (auth_refused >= 1); w1 renders the job,
#      identical. Refused before any socket: a 0.0.0.0 bind without keys, a worker
#      --connect to 10.0.0.1 without keys (exit 2); a bad allow-list line: exit 2, FILE:LINE.
#   7. a worker never opens a path named by a scene: `evil_peer --coordinator` serves a
#      scene whose plyFile is "../canary.ply" (a valid PLY there, relative to the
#      worker's folder), then one with an absolute path to a valid PLY: the worker answers
#      ERROR (a control scene without plyFile gets a RESULT) and keeps running. The
#      control scene again with its MANIFEST sent ahead of the TILE (what the coordinator
#      does): RESULT with no FETCH of the manifest; with a mismatched one sent ahead: the
#      worker drops it, fetches the real one (one FETCH) and answers RESULT; with its
#      XML's BLOB served once with wrong bytes: the worker finds out on its loader, fetches
#      it again (two FETCHes) and answers RESULT.
#   8. a worker that fails every tile and stays (evil_peer failstay=W, heartbeating)
#      next to an honest worker: the honest worker keeps getting tiles (the failed ones
#      included), the failing one is blocklisted, the job finishes, identical.
#   9. a HELLO repeated before anything else (evil_peer rehello): WELCOME twice, one
#      session (sessions == 3 with two honest workers), no "said HELLO again".
#  10. a connection that meets itself: a worker connecting to a port of the ephemeral
#      range where nothing listens yet may get that very port as its own and talk to
#      itself (it held the port, and a coordinator could not bind it). Forced with a
#      source address (tcp://127.0.0.1:P;127.0.0.1:P): the worker logs it, drops the
#      connection, receives none of its own HELLOs, makes fewer than 200 connection
#      attempts in 2 s (no reconnect loop: counted in a network namespace of its own,
#      skipped where none can be made) and exits 0 on SIGTERM.
#  11. the coordinator's loop stalls: its loop thread frozen for 6 s (tests/freeze_thread,
#      ptrace; the ZeroMQ I/O thread keeps reading) while evil_peer floods it and hangs
#      up. libzmq 4.3.4 aborts ("Assertion failed: !_io_error") when a heartbeat falls due
#      on a connection that ended while its queue was full; the coordinator sends no
#      ZeroMQ heartbeats, so it stays up, then an honest worker renders the job,
#      identical. Skipped (with a note) where ptrace is not allowed.
#  12. the coordinator frozen (SIGSTOP) for 2.5 x --timeout-ms while two workers render,
#      then SIGCONT: each worker ends its session ("the coordinator went silent") and
#      makes a new connection (ZeroMQ's heartbeats used to drop the dead one; now the
#      worker does), says HELLO again, and the job finishes: exit 0, identical,
#      tiles_rendered == tiles_total, four sessions.
#
# Run from the repository root:
#   tests/e2e_faults.sh
#   TESSERA_BIN=build/asan/bin/tessera TESSERA_BINDIR=build/asan/bin TESSERA_OUT=build/asan \
#       tests/e2e_faults.sh
# Environment: TESSERA_BIN (default bin/tessera), TESSERA_BINDIR (default bin),
# TESSERA_OUT (default build/release; the peer is $TESSERA_OUT/tests/evil_peer),
# TESSERA_FAULTS_CASES (e.g. "1 4": only those cases), TESSERA_FAULTS_SEED (case 1),
# TESSERA_TEST_KEEP=1 (keep the temporary folder with every log, to debug a failure).
# Every bound is multiplied by 5 for a sanitizer build; any sanitizer report on the
# stderr of any process fails the case that ran it. Every process started is tracked
# and killed on exit; every wait is bounded; each case gets its own random port below
# the ephemeral range (retried on another if the coordinator cannot bind). Prints one
# "ok"/"FAIL" line per case with its wall time and figures, then a summary; exits 1 if
# any case failed.
# shellcheck disable=SC2317  # functions reached through traps and run_case "$fn"
set -u

BINDIR=${TESSERA_BINDIR:-bin}
BIN=${TESSERA_BIN:-$BINDIR/tessera}
OUTV=${TESSERA_OUT:-build/release}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_faults: no tessera binary at '${TESSERA_BIN:-$BINDIR/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
PEER="$OUTV/tests/evil_peer"
FREEZE="$OUTV/tests/freeze_thread"
if [ ! -x "$PEER" ]; then
    echo "e2e_faults: no evil peer at '$PEER' (make tests, or set TESSERA_OUT)"
    exit 1
fi
PEER="$(cd "$(dirname "$PEER")" && pwd)/$(basename "$PEER")"
if [ ! -f scenes/orbit.xml ] || [ ! -f tests/data/ok_scene.xml ]; then
    echo "e2e_faults: run me from the repository root (scenes/orbit.xml not found)"
    exit 1
fi
if [ ! -f scenes/meshes/knot.ply ] || [ ! -f scenes/meshes/blob.ply ]; then
    echo "e2e_faults: scenes/meshes/*.ply are missing (run make)"
    exit 1
fi
if ! command -v python3 >/dev/null 2>&1; then
    echo "e2e_faults: python3 is needed to read --stats"
    exit 1
fi
ROOT=$PWD

# Sanitizer builds run several times slower: every bound is multiplied by SCALE.
SCALE=1
if grep -qa '__asan_init' "$BIN" 2>/dev/null; then
    SCALE=5
fi
T_REF=$((90 * SCALE))    # one reference `tessera render`
T_JOB=$((60 * SCALE))    # one coordinator job
T_START=$((20 * SCALE))  # a job's first images
T_STOP=$((5 * SCALE))    # a worker's exit after SIGTERM
T_REFUSE=$((10 * SCALE)) # a refused worker's exit
T_USAGE=$((5 * SCALE))   # a command refused before it opens anything
T_PEER=$((40 * SCALE))   # an evil peer's run
T_STALL=$((3 * SCALE))   # case 8: longest time without a tile done
# Liveness of the jobs where workers die or freeze (the defaults are 1000/10000 ms).
HB_MS=200
TIMEOUT_MS=1000
LIVE=(--heartbeat-ms "$HB_MS" --timeout-ms "$TIMEOUT_MS")
FREEZE_MS=$((TIMEOUT_MS * 5 / 2))
KILLS=20
# Peak RSS allowed to the coordinator under hostile peers (KiB); sanitizer builds keep
# shadow memory and a quarantine of freed blocks.
RSS_MAX_KB=$((256 * 1024))
[ "$SCALE" = 1 ] || RSS_MAX_KB=$((2048 * 1024))

PROCS_NAME=e2e_faults
PROCS_CASES=${TESSERA_FAULTS_CASES:-}
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"


# No tile lost, none accepted twice.
farm_exact() {
    local want=$(($(fs tiles_total) - $(fs tiles_restored)))
    [ "$(fs tiles_rendered)" -eq "$want" ] ||
        WHY+="stats: tiles_rendered $(fs tiles_rendered) != tiles_total $(fs tiles_total) - tiles_restored $(fs tiles_restored); "
}

count_lines() {
    if [ -f "$2" ]; then grep -Ec -- "$1" "$2"; else echo 0; fi
}

# coordinator's peak resident set (VmHWM, KiB), or empty
vm_hwm() {
    local k v _u
    while read -r k v _u; do
        if [ "$k" = "VmHWM:" ]; then
            echo "$v"
            return
        fi
    done <"/proc/$1/status" 2>/dev/null
}

# ---- scenes ---------------------------------------------------------------
# BIG: orbit.xml at 400x300 (48 images, ~7.5 s of one thread in the optimised build);
# MID: orbit.xml as it is (320x240, ~5 s); TWO: two cameras 160 and 64 pixels wide;
# OK: tests/data/ok_scene.xml (two 64x48 images). PLY paths made absolute.
SC="$TMP/scenes"
mkdir -p "$SC"
MESHES="$ROOT/scenes/meshes"
sed -e 's|<ImageResolution>320 240</ImageResolution>|<ImageResolution>400 300</ImageResolution>|' \
    -e 's|<ImageName>orbit_%04d.png</ImageName>|<ImageName>faults_%04d.png</ImageName>|' \
    -e "s|plyFile=\"meshes/|plyFile=\"$MESHES/|g" scenes/orbit.xml >"$SC/big.xml"
sed -e 's|<ImageName>orbit_%04d.png</ImageName>|<ImageName>hostile_%04d.png</ImageName>|' \
    -e "s|plyFile=\"meshes/|plyFile=\"$MESHES/|g" scenes/orbit.xml >"$SC/mid.xml"
for s in big mid; do
    if grep -q 'plyFile="meshes/' "$SC/$s.xml" || ! grep -Eq '<ImageName>(faults|hostile)_' "$SC/$s.xml"; then
        echo "note: $s.xml: scenes/orbit.xml changed; the generated job may be wrong"
    fi
done
grep -q '<ImageResolution>400 300<' "$SC/big.xml" || echo "note: big.xml: orbit.xml is no longer 320x240"
# two cameras: A 160x80 (fail_a.png), B 64x48 (fail_b.png); the PLY mesh made inline
sed -e '0,/<ImageResolution>64 48<\/ImageResolution>/s//<ImageResolution>160 80<\/ImageResolution>/' \
    -e 's|<ImageName>ok_front.png</ImageName>|<ImageName>fail_a.png</ImageName>|' \
    -e 's|<ImageName>ok_side.png</ImageName>|<ImageName>fail_b.png</ImageName>|' \
    -e 's|<Faces plyFile="ok_tetra.ply"/>|<Faces>5 6 7</Faces>|' tests/data/ok_scene.xml >"$SC/two.xml"
WIDTH_A=160
if ! grep -q '<ImageResolution>160 80<' "$SC/two.xml" || grep -q plyFile "$SC/two.xml"; then
    echo "note: two.xml: tests/data/ok_scene.xml changed; case 5 may be wrong"
fi
OKSCENE="$ROOT/tests/data/ok_scene.xml"

echo "== reference: tessera render -q -j 2 of the generated scenes ($BIN, time scale x$SCALE)"
REF="$TMP/ref"
CD="$TMP/refcase"
mkdir -p "$CD"
WHY=""
t0=$(now_ms)
for s in big mid two ok; do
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
for s in big:48 mid:48 two:2 ok:2; do
    n=$(find "$REF/${s%%:*}" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l)
    [ "$n" -eq "${s#*:}" ] || WHY+="render of ${s%%:*} wrote $n images, expected ${s#*:}; "
done
check_sanitizers "$CD"
report "reference renders (48 + 48 + 2 + 2 images) [$(since "$t0") s]"
if [ -n "$WHY" ]; then
    echo "e2e_faults: no reference images, nothing to compare with"
    exit 1
fi

# ---- 1. SIGKILL x20 --------------------------------------------------------
case_sigkill() {
    local seed=${TESSERA_FAULTS_SEED:-$RANDOM}
    RANDOM=$seed
    local kills=0 job=0 n=0 c v ms same=0 want=0 requeued=0 dropped=0 perjob=""
    local -a wp=()
    start_worker "wk$n" -j 1
    wp[0]=$SPID
    n=$((n + 1))
    start_worker "wk$n" -j 1
    wp[1]=$SPID
    n=$((n + 1))
    while [ "$kills" -lt "$KILLS" ] && [ "$job" -lt 8 ]; do
        job=$((job + 1))
        local k0=$kills
        start_proc "coord$job" "$BIN" coordinator --bind "$EP" -o "$CD/out$job" --tile 32 \
            --stats "$CD/stats$job.json" "${LIVE[@]}" -q -v "$SC/big.xml"
        c=$SPID
        while [ "$kills" -lt "$KILLS" ] && alive "$c"; do
            ms=$((100 + RANDOM % 501))
            sleep "$((ms / 1000)).$(printf '%03d' $((ms % 1000)))"
            alive "$c" || break
            v=$((RANDOM % 2))
            kill_hard "${wp[$v]}"
            [ "$RC" = 137 ] || WHY+="killed worker ${PNAME[${wp[$v]}]} exited $RC, expected 137; "
            kills=$((kills + 1))
            start_worker "wk$n" -j 1
            wp[v]=$SPID
            n=$((n + 1))
        done
        if ! coord_finish "$c" "coord$job" 0 "$T_JOB"; then
            [ "$BIND_FAILED" = 1 ] && return
            break
        fi
        perjob+="${perjob:+/}$((kills - k0))"
        check_same "$CD/out$job" "$REF/big"
        same=$((same + NSAME))
        want=$((want + NWANT))
        if read_farm "$CD/stats$job.json"; then
            farm_exact
            farm_is tiles_restored -eq 0
            farm_is images_failed -eq 0
            farm_is duplicates_differing -eq 0
            requeued=$((requeued + $(fs tiles_requeued)))
            dropped=$((dropped + $(fs results_dropped)))
        fi
    done
    [ "$kills" -ge "$KILLS" ] || WHY+="only $kills kills in $job jobs; "
    alive "${wp[0]}" && alive "${wp[1]}" || WHY+="a surviving worker exited; "
    check_worker_logs "$CD"/w*.err
    INFO="seed $seed; $kills SIGKILLs survived in $job job(s) (kills per job $perjob); images identical $same/$want; tiles_requeued $requeued; results_dropped $dropped"
}

# wait_working COORD_PID WHAT: waits (at most T_START s) until both workers w1 and w2
# joined and a first image of big.xml is written. 0 when the job is still running
# then; otherwise the job ended too soon to freeze WHAT in it (noted in WHY), 1.
wait_working() {
    local c=$1 what=$2 n deadline=$(($(now_ms) + T_START * 1000))
    while alive "$c" && [ "$(now_ms)" -lt "$deadline" ]; do
        n=$(find "$CD/out" -maxdepth 1 -name 'faults_*.png' 2>/dev/null | wc -l)
        [ "$n" -ge 1 ] && [ "$(count_lines 'worker w[12] joined' "$CD/coord.err")" -ge 2 ] && break
        sleep 0.02
    done
    if ! alive "$c"; then
        coord_finish "$c" coord 0 1
        WHY+="the job ended before $what could be frozen: make it bigger; "
        return 1
    fi
    [ "$(count_lines 'worker w[12] joined' "$CD/coord.err")" -ge 2 ] || WHY+="the workers did not both join within $T_START s; "
    return 0
}

# ---- 2. SIGSTOP ------------------------------------------------------------
case_sigstop() {
    local c w1 w2 t_stop silent_s="" n
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --tile 32 --stats "$CD/stats.json" \
        "${LIVE[@]}" -q -v "$SC/big.xml"
    c=$SPID
    start_worker w1 -j 1
    w1=$SPID
    start_worker w2 -j 1
    w2=$SPID
    wait_working "$c" "a worker" || return
    kill -STOP "$w1"
    t_stop=$(now_ms)
    while [ $(($(now_ms) - t_stop)) -lt "$FREEZE_MS" ]; do
        if [ -z "$silent_s" ] && grep -q 'worker w1 went silent' "$CD/coord.err"; then
            silent_s=$(since "$t_stop")
        fi
        sleep 0.02
    done
    kill -CONT "$w1"
    [ -n "$silent_s" ] || WHY+="no 'worker w1 went silent' within the ${FREEZE_MS} ms freeze (--timeout-ms $TIMEOUT_MS); "
    alive "$c" || WHY+="the job ended while w1 was frozen: make it bigger; "
    coord_finish "$c" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/big"
    grep -q 'worker w1 is back' "$CD/coord.err" || WHY+="no 'worker w1 is back' in the log; "
    if grep -q 'worker w1 left' "$CD/coord.err"; then
        WHY+="w1 did not keep its session: '$(grep -m1 'worker w1 left' "$CD/coord.err")' (worker log: $(oneline "$CD/w1.err")); "
    fi
    grep -q 'worker w2 went silent\|worker w2 left' "$CD/coord.err" && WHY+="w2 was taken for silent or gone: $(grep -m1 'worker w2 went\|worker w2 left' "$CD/coord.err"); "
    if read_farm "$CD/stats.json"; then
        farm_exact
        farm_is duplicates_differing -eq 0
        farm_is worker_faults -eq 0
        farm_is violations -eq 0
        farm_is sessions -eq 2
    fi
    alive "$w1" || { WHY+="the frozen worker exited; "; return; }
    local figs
    figs="w1 silent after ${silent_s:-?} s of ${FREEZE_MS} ms frozen; tiles_requeued $(fs tiles_requeued); results_dropped $(fs results_dropped); sessions $(fs sessions)"
    # the woken worker alone renders another job
    stop_worker "$w2"
    start_proc coord2 "$BIN" coordinator --bind "$EP" -o "$CD/out2" "${LIVE[@]}" -q -v "$OKSCENE"
    if coord_finish "$SPID" coord2 0 "$T_JOB"; then
        local before=$WHY
        check_same "$CD/out2" "$REF/ok"
        [ "$WHY" = "$before" ] || WHY+="(those of the second job, rendered by w1 alone); "
        grep -q 'worker w1 joined' "$CD/coord2.err" || WHY+="w1 did not join the second job; "
    fi
    check_worker_logs "$CD"/w*.err
    INFO="$figs; then w1 alone rendered a second job"
}

# ---- 3. kill -9 of the coordinator, --resume ------------------------------
case_resume() {
    local c w1 w2 n=0 args
    args=(--bind "$EP" -o "$CD/out" --tile 32 --stats "$CD/stats.json" "${LIVE[@]}" -q -v "$SC/big.xml")
    start_proc coord1 "$BIN" coordinator "${args[@]}"
    c=$SPID
    start_worker w1 -j 1
    w1=$SPID
    start_worker w2 -j 1
    w2=$SPID
    local deadline=$(($(now_ms) + T_START * 1000))
    while alive "$c" && [ "$(now_ms)" -lt "$deadline" ]; do
        n=$(find "$CD/out" -maxdepth 1 -name 'faults_*.png' 2>/dev/null | wc -l)
        [ "$n" -ge 8 ] && break
        sleep 0.01
    done
    if ! alive "$c"; then
        coord_finish "$c" coord1 0 1
        WHY+="the job ended before the coordinator could be killed: make it bigger; "
        return
    fi
    [ "$n" -ge 8 ] || WHY+="only $n images within $T_START s; "
    sleep 0.0$((RANDOM % 10)) # not just at an image's end
    kill_hard "$c"
    [ "$RC" = 137 ] || WHY+="the killed coordinator's status is $RC, expected 137; "
    # what the killed coordinator left: images (their inode and mtime), the journal
    local snap nimg
    snap=$(cd "$CD/out" && find . -maxdepth 1 -name 'faults_*.png' -printf '%f %i %T@\n' | sort)
    nimg=$(printf '%s\n' "$snap" | grep -c .)
    [ -f "$CD/out/.tessera-journal" ] || WHY+="no .tessera-journal after kill -9 mid-job; "
    [ "$nimg" -ge 1 ] && [ "$nimg" -lt 48 ] || WHY+="$nimg of 48 images on disk at the kill: not mid-job; "
    local left_tmp
    left_tmp=$(find "$CD/out" -maxdepth 1 -name '*.tmp.*' | wc -l)
    start_proc coord2 "$BIN" coordinator "${args[@]}" --resume
    c=$SPID
    coord_finish "$c" coord2 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/big"
    local line k t m
    line=$(grep -m1 'tessera: resuming:' "$CD/coord2.err")
    if [[ $line =~ resuming:\ ([0-9]+)\ images?\ complete\ on\ disk,\ ([0-9]+)\ tiles?\ of\ ([0-9]+)\ images?\ restored ]]; then
        k=${BASH_REMATCH[1]}
        t=${BASH_REMATCH[2]}
        m=${BASH_REMATCH[3]}
        [ "$k" -ge 1 ] || WHY+="resume found $k images complete, expected >= 1; "
        [ "$k" -eq "$nimg" ] || WHY+="resume found $k images complete, $nimg were on disk; "
        [ "$t" -ge 1 ] && [ "$m" -ge 1 ] || WHY+="resume restored $t tiles of $m images from the journal, expected >= 1; "
    else
        WHY+="no 'resuming: K images complete on disk, T tiles of M images restored' line (stderr: $(oneline "$CD/coord2.err")); "
        k="?" t="?" m="?"
    fi
    local snap2
    snap2=$(cd "$CD/out" && printf '%s\n' "$snap" | while read -r f _ _; do
        [ -n "$f" ] && find . -maxdepth 1 -name "$f" -printf '%f %i %T@\n'
    done | sort)
    [ "$snap" = "$snap2" ] || WHY+="images written before the kill were rewritten (inode or mtime changed): $(diff <(printf '%s\n' "$snap") <(printf '%s\n' "$snap2") | grep '^>' | head -2 | tr '\n' ' '); "
    if read_farm "$CD/stats.json"; then
        farm_exact
        [ "$t" = "$(fs tiles_restored)" ] || WHY+="stats: tiles_restored $(fs tiles_restored), the log said $t; "
        [ "$k" = "$(fs images_skipped)" ] || WHY+="stats: images_skipped $(fs images_skipped), the log said $k; "
        farm_is tiles_total -eq $(((48 - nimg) * 130))
    fi
    alive "$w1" && alive "$w2" || WHY+="a worker exited across the coordinator's restart; "
    check_worker_logs "$CD"/w*.err
    INFO="killed with $nimg/48 images on disk; resumed: $k images complete on disk, $t tiles of $m images restored from the journal; tiles_rendered $(fs tiles_rendered) of tiles_total $(fs tiles_total); temporaries left by the kill: $left_tmp (cleaned)"
}

# ---- 4. hostile peers --------------------------------------------------------
case_hostile() {
    local c w hwm="" h e p
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --tile 32 --stats "$CD/stats.json" \
        "${LIVE[@]}" -q -v "$SC/mid.xml"
    c=$SPID
    start_worker w1 -j 1
    w=$SPID
    start_proc evil_dup "$PEER" "$EP" duplicate
    start_proc evil_forged "$PEER" "$EP" forged
    start_proc evil_flood "$PEER" "$EP" flood
    start_proc evil_misc "$PEER" "$EP" garbage truncated giant wrongtype
    local deadline=$(($(now_ms) + T_JOB * 1000))
    while alive "$c" && [ "$(now_ms)" -lt "$deadline" ]; do
        h=$(vm_hwm "$c")
        [ -n "$h" ] && hwm=$h
        sleep 0.05
    done
    # every mode has printed its line before the job ended
    local peers_done=1
    for e in evil_dup:1 evil_forged:1 evil_flood:1 evil_misc:4; do
        [ "$(count_lines . "$CD/${e%:*}.out")" -ge "${e#*:}" ] || peers_done=0
    done
    coord_finish "$c" coord 0 5 || return
    for p in "${PIDS[@]}"; do
        case "${PNAME[$p]}" in
        evil*)
            if ! wait_pid "$p" "$T_PEER"; then
                WHY+="${PNAME[$p]} did not finish within $T_PEER s; "
                kill_hard "$p"
            elif [ "$RC" -ne 0 ]; then
                WHY+="${PNAME[$p]} exited $RC ($(oneline "$CD/${PNAME[$p]}.err")); "
            fi
            ;;
        esac
    done
    [ "$peers_done" = 1 ] || WHY+="the job ended before every evil peer had finished: make it bigger; "
    check_same "$CD/out" "$REF/mid"
    local nfault nblock
    nfault=$(count_lines 'tessera: worker .*: fault [0-9]+ of 3' "$CD/coord.err")
    nblock=$(count_lines 'is blocklisted for this job' "$CD/coord.err")
    [ "$nfault" -ge 1 ] || WHY+="no fault line in the coordinator's log; "
    [ "$nblock" -ge 1 ] || WHY+="no worker blocklisted in the coordinator's log; "
    grep -q 'returned a re-issued tile' "$CD/evil_dup.out" || WHY+="the duplicate peer: $(oneline "$CD/evil_dup.out"); "
    grep -Eq 'took [1-9][0-9]* tiles' "$CD/evil_forged.out" || WHY+="the forged peer got no tile: $(oneline "$CD/evil_forged.out"); "
    if read_farm "$CD/stats.json"; then
        farm_exact
        farm_is violations -ge 1
        farm_is duplicates_differing -ge 1
        farm_is workers_blocklisted -ge 1
        farm_is images_failed -eq 0
    fi
    if [ -z "$hwm" ]; then
        WHY+="could not read the coordinator's VmHWM; "
    elif [ "$hwm" -gt "$RSS_MAX_KB" ]; then
        WHY+="coordinator peak RSS $((hwm / 1024)) MiB, over $((RSS_MAX_KB / 1024)) MiB; "
    fi
    alive "$w" || WHY+="the honest worker exited; "
    check_worker_logs "$CD"/w*.err
    INFO="coordinator peak RSS $((${hwm:-0} / 1024)) MiB; $nfault fault lines, $nblock blocklisted; violations $(fs violations), duplicates_differing $(fs duplicates_differing), results_dropped $(fs results_dropped), tiles_requeued $(fs tiles_requeued), sessions $(fs sessions)"
}

# ---- 5. a tile failing on every worker ---------------------------------------
case_tile_fail() {
    local c i p ok=1
    # default liveness: the failers (which send no heartbeat) stay connected for their 3 s
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --tile 32 --stats "$CD/stats.json" \
        -q -v "$SC/two.xml"
    c=$SPID
    local fp=()
    for i in 1 2 3; do
        start_proc "evil_fail$i" "$PEER" "$EP" "fail=$WIDTH_A"
        fp+=("$SPID")
    done
    for p in "${fp[@]}"; do
        if ! wait_pid "$p" "$T_PEER"; then
            WHY+="${PNAME[$p]} did not finish within $T_PEER s; "
            kill_hard "$p"
            ok=0
        fi
    done
    if ! alive "$c"; then
        coord_finish "$c" coord 1 1
        WHY+="the coordinator ended before an honest worker came (it must wait for image B); "
        return
    fi
    [ "$ok" = 1 ] || return
    # all three were there (welcomed) before the first failure, each with 256 tiles of
    # credit: each must have been offered, and have failed, tiles of the image
    local nj lf
    nj=$(count_lines 'worker evil-fail-[0-9]+ joined' "$CD/coord.err")
    lf=$(grep -n 'evil-fail-[0-9]* failed a tile' "$CD/coord.err" | head -1 | cut -d: -f1)
    [ "$nj" -eq 3 ] && [ -n "$lf" ] && [ "$(head -n "$lf" "$CD/coord.err" | grep -c 'evil-fail-[0-9]* joined')" -eq 3 ] ||
        WHY+="(setup) the three failers were not all welcomed before the first failure; "
    for i in 1 2 3; do
        grep -Eq 'failed [1-9][0-9]* tiles' "$CD/evil_fail$i.out" ||
            WHY+="evil_fail$i was given no tile in its 3 s with 256 tiles of credit while the image's tiles were pending ($(oneline "$CD/evil_fail$i.out")); "
    done
    start_worker w1 -j 1
    coord_finish "$c" coord 1 "$T_JOB" || [ "$BIND_FAILED" = 0 ] || return
    check_same "$CD/out" "$REF/two" fail_b.png
    local line n
    n=$(count_lines 'fail_a\.png' "$CD/coord.err")
    line=$(grep -m1 'fail_a\.png' "$CD/coord.err")
    [ "$n" -eq 1 ] || WHY+="$n log lines name fail_a.png, expected 1; "
    if ! [[ $line =~ ^tessera:\ .*two\.xml:\ image\ fail_a\.png\ failed:\ a\ tile\ failed\ on\ (3\ workers|.*every|.*no\ other\ worker) ]]; then
        WHY+="the failure line is not 'FILE: image fail_a.png failed: a tile failed on 3 workers' (or on every worker): '$line'; "
    fi
    if read_farm "$CD/stats.json"; then
        farm_is images_failed -eq 1
        farm_is tile_errors -ge 3
        farm_is tiles_rendered -eq 4 # fail_b.png's 2 x 2 tiles, none of the failed image
    fi
    check_worker_logs "$CD"/w*.err
    INFO="'${line#tessera: }'; tile_errors $(fs tile_errors), tiles_requeued $(fs tiles_requeued); peers: $(cat "$CD"/evil_fail*.out 2>/dev/null | sed 's/^evil_peer: //' | tr '\n' ';')"
}

# ---- 6. keys -----------------------------------------------------------------
# refused_worker NAME EXPECT ARGS...: a worker (without -v) that must exit 1 within
# T_REFUSE with one line on stderr containing EXPECT.
refused_worker() {
    local name=$1 expect=$2 pid t0 n
    shift 2
    t0=$(now_ms)
    PROC_CWD="$CD/keys"
    start_proc "$name" "$BIN" worker --connect "$EP" --name "$name" -j 1 "$@"
    PROC_CWD=""
    pid=$SPID
    if ! wait_pid "$pid" "$T_REFUSE"; then
        WHY+="$name still running $T_REFUSE s after it was started; "
        kill_hard "$pid"
        return
    fi
    REFUSE_S+="$name $(since "$t0") s, "
    [ "$RC" -eq 1 ] || WHY+="$name exited $RC, expected 1; "
    n=$(count_lines . "$CD/$name.err")
    grep -Fq -- "$expect" "$CD/$name.err" || WHY+="$name did not say '$expect': $(oneline "$CD/$name.err"); "
    [ "$n" -eq 1 ] || WHY+="$name wrote $n lines on stderr, expected one: $(oneline "$CD/$name.err" 400); "
}

# refused_cmd NAME EXPECT ARGS...: a command that must exit 2 within T_USAGE with one
# line on stderr containing EXPECT.
refused_cmd() {
    local name=$1 expect=$2
    shift 2
    PROC_CWD="$CD/keys"
    start_proc "$name" "$@"
    PROC_CWD=""
    if ! wait_pid "$SPID" "$T_USAGE"; then
        WHY+="$name still running after $T_USAGE s; "
        kill_hard "$SPID"
        return
    fi
    [ "$RC" -eq 2 ] || WHY+="$name exited $RC, expected 2; "
    [ "$(count_lines . "$CD/$name.err")" -eq 1 ] || WHY+="$name: not one line on stderr: $(oneline "$CD/$name.err"); "
    grep -Fq -- "$expect" "$CD/$name.err" || WHY+="$name did not say '$expect': $(oneline "$CD/$name.err"); "
}

case_keys() {
    local k="$CD/keys" c name sum1 sum2 mode
    mkdir -p "$k"
    for name in coord w1 w2; do
        (cd "$k" && "$BIN" keygen "$name") >"$CD/keygen_$name.out" 2>"$CD/keygen_$name.err" ||
            WHY+="keygen $name failed: $(oneline "$CD/keygen_$name.err"); "
    done
    [ -z "$WHY" ] || return
    mode=$(stat -c %a "$k/w1.key")
    [ "$mode" = 600 ] || WHY+="w1.key has mode $mode, expected 600; "
    sum1=$(cat "$k/w1.key" "$k/w1.pub" | cksum)
    refused_cmd keygen_again "exists" "$BIN" keygen w1
    sum2=$(cat "$k/w1.key" "$k/w1.pub" | cksum)
    [ "$sum1" = "$sum2" ] || WHY+="keygen changed an existing key pair; "
    cp "$k/w1.pub" "$k/allow"
    local w2pub
    w2pub=$(grep -v '^#' "$k/w2.pub" | grep -m1 .)
    start_proc coord "$BIN" coordinator --bind "$EP" --key "$k/coord.key" --allow "$k/allow" \
        -o "$CD/out" --stats "$CD/stats.json" -q -v "$OKSCENE"
    c=$SPID
    REFUSE_S=""
    refused_worker wnokey "the coordinator requires keys"
    refused_worker ww2 "refused this worker's key" --key w2.key --server-key coord.pub
    refused_worker ww1bad "secure handshake failed: is --server-key" --key w1.key --server-key w2.pub
    if ! alive "$c"; then
        coord_finish "$c" coord 0 1
        WHY+="the coordinator ended before the allowed worker came; "
        return
    fi
    PROC_CWD=$k
    start_worker w1 -j 2 --key w1.key --server-key coord.pub
    PROC_CWD=""
    coord_finish "$c" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/ok"
    grep -Fq "tessera: refused a worker from 127.0.0.1: its key is not on the allow-list: $w2pub" "$CD/coord.err" ||
        WHY+="no 'refused a worker from 127.0.0.1: its key is not on the allow-list: <w2's key>' (stderr: $(oneline "$CD/coord.err")); "
    for name in wnokey ww2 ww1bad; do
        grep -q "worker $name joined" "$CD/coord.err" && WHY+="$name joined the job; "
    done
    if read_farm "$CD/stats.json"; then
        farm_exact
        farm_is auth_refused -ge 1
        farm_is sessions -eq 1
    fi
    # refused before any socket is opened: no keys on a reachable endpoint
    local p0
    p0=$((PORT + 1))
    refused_cmd coord_any "--key" "$BIN" coordinator --bind "tcp://0.0.0.0:$p0" -o "$CD/out_any" -q "$OKSCENE"
    [ ! -e "$CD/out_any" ] || WHY+="the refused 0.0.0.0 coordinator made its output folder; "
    refused_cmd worker_remote "--key" "$BIN" worker --connect "tcp://10.0.0.1:$p0" -j 1
    # a corrupted allow-list line
    { cat "$k/w1.pub"; echo "this is not a key"; cat "$k/w2.pub"; } >"$k/bad.allow"
    local badline
    badline=$(grep -n 'this is not a key' "$k/bad.allow" | cut -d: -f1)
    refused_cmd coord_badallow "bad.allow:$badline:" "$BIN" coordinator --bind "$EP" --key "$k/coord.key" \
        --allow "$k/bad.allow" -o "$CD/out_bad" -q "$OKSCENE"
    check_worker_logs "$CD"/w1.err
    INFO="refused workers exited after: ${REFUSE_S%, }; auth_refused $(fs auth_refused); sessions $(fs sessions)"
}

# ---- 7. no path from a scene is opened -----------------------------------------
case_no_paths() {
    local w s out
    mkdir -p "$CD/wd" "$CD/abs"
    cp tests/data/ok_tetra.ply "$CD/canary.ply"
    cp tests/data/ok_tetra.ply "$CD/abs/canary.ply"
    # 8x8 (the peer asks for an 8x8 tile of an 8x8 image); the control has no plyFile
    local base='s|<ImageResolution>64 48</ImageResolution>|<ImageResolution>8 8</ImageResolution>|'
    sed -e "$base" -e 's|<Faces plyFile="ok_tetra.ply"/>|<Faces>5 6 7</Faces>|' "$OKSCENE" >"$CD/ctl.xml"
    sed -e "$base" -e 's|plyFile="ok_tetra.ply"|plyFile="../canary.ply"|' "$OKSCENE" >"$CD/rel.xml"
    sed -e "$base" -e "s|plyFile=\"ok_tetra.ply\"|plyFile=\"$CD/abs/canary.ply\"|" "$OKSCENE" >"$CD/abs.xml"
    grep -q plyFile "$CD/ctl.xml" && WHY+="the control scene still has a plyFile; "
    # the control scene under other hashes (the worker has ctl cached once it ran)
    { cat "$CD/ctl.xml"; echo '<!-- offered -->'; } >"$CD/offer.xml"
    { cat "$CD/ctl.xml"; echo '<!-- offered, mismatched -->'; } >"$CD/badoffer.xml"
    { cat "$CD/ctl.xml"; echo '<!-- its bytes wrong once -->'; } >"$CD/badblob.xml"
    PROC_CWD="$CD/wd"
    start_worker w1 -j 1
    PROC_CWD=""
    w=$SPID
    local answers="" fetches offer
    for s in ctl rel abs offer badoffer badblob; do
        offer=""
        case "$s" in offer | badoffer | badblob) offer=$s ;; esac
        start_proc "evil_coord_$s" "$PEER" --coordinator "$EP" "$CD/$s.xml" $offer
        if ! wait_pid "$SPID" "$T_PEER"; then
            WHY+="the evil coordinator ($s) did not finish within $T_PEER s; "
            kill_hard "$SPID"
            continue
        fi
        if [ "$RC" -ne 0 ] && grep -q 'cannot bind' "$CD/evil_coord_$s.err"; then
            BIND_FAILED=1
            return
        fi
        out=$(head -c 300 "$CD/evil_coord_$s.out")
        fetches=$(sed -n 's/^manifest fetches: //p' "$CD/evil_coord_$s.out")
        out=${out%%$'\n'*}
        answers+="$s: $out (manifest fetches ${fetches:-?}); "
        case "$s" in
        ctl) [ "$out" = RESULT ] && [ "$fetches" = 1 ] || WHY+="the control scene (no plyFile) got '$out' after ${fetches:-?} manifest fetches, expected RESULT after 1: the check proves nothing; " ;;
        offer) [ "$out" = RESULT ] && [ "$fetches" = 0 ] || WHY+="the control scene with its MANIFEST sent ahead got '$out' after ${fetches:-?} manifest fetches, expected RESULT after 0; " ;;
        badoffer) [ "$out" = RESULT ] && [ "$fetches" = 1 ] || WHY+="the control scene after a mismatched MANIFEST got '$out' after ${fetches:-?} manifest fetches, expected RESULT after 1; " ;;
        badblob)
            local bf
            bf=$(sed -n 's/^blob fetches: //p' "$CD/evil_coord_$s.out")
            answers+="blob fetches ${bf:-?}; "
            [ "$out" = RESULT ] && [ "$bf" = 2 ] || WHY+="the control scene whose BLOB came with wrong bytes once got '$out' after ${bf:-?} blob fetches, expected RESULT after 2; " ;;
        rel) [[ $out == "ERROR: "*"../canary.ply"* ]] || WHY+="plyFile=\"../canary.ply\": the worker answered '$out', expected ERROR naming it; " ;;
        abs) [[ $out == "ERROR: "*"$CD/abs/canary.ply"* ]] || WHY+="plyFile absolute: the worker answered '$out', expected ERROR naming it; " ;;
        esac
        alive "$w" || {
            WHY+="the worker exited after the $s scene; "
            return
        }
    done
    [ -z "$(find "$CD/wd" -mindepth 1)" ] || WHY+="files appeared in the worker's folder: $(find "$CD/wd" -mindepth 1 | head -3 | tr '\n' ' '); "
    INFO="${answers%; }"
}

# ---- 8. a failing worker that stays next to an honest one ----------------------
case_failstay() {
    local c f w st="$CD/status.json" last=-1 t_last now done_at_fail=""
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --tile 32 --stats "$CD/stats.json" \
        --status "$st" -q -v "$SC/mid.xml"
    c=$SPID
    start_proc evil_failstay "$PEER" "$EP" "failstay=320"
    f=$SPID
    # the failer first (it credits after 1 s), then the honest worker
    local deadline=$(($(now_ms) + T_START * 1000))
    until grep -q 'worker evil-fail-[0-9]* joined' "$CD/coord.err" || [ "$(now_ms)" -ge "$deadline" ]; do
        sleep 0.01
    done
    start_worker w1 -j 2
    w=$SPID
    t_last=$(now_ms)
    deadline=$(($(now_ms) + T_JOB * 1000))
    local stalled=""
    while alive "$c" && [ "$(now_ms)" -lt "$deadline" ]; do
        now=$(now_ms)
        local s="" d
        IFS= read -r s <"$st" 2>/dev/null
        if [[ $s =~ \"tiles_done\":\ *([0-9]+) ]]; then
            d=${BASH_REMATCH[1]}
            if [ "$d" != "$last" ]; then
                last=$d
                t_last=$now
            fi
        fi
        if [ -z "$done_at_fail" ] && grep -q 'worker evil-fail-[0-9]* failed a tile' "$CD/coord.err"; then
            done_at_fail=$last
        fi
        if [ $((now - t_last)) -gt $((T_STALL * 1000)) ] && alive "$f"; then
            stalled="tiles_done stuck at $last for $T_STALL s while the failing worker is connected"
            break
        fi
        sleep 0.05
    done
    if [ -n "$stalled" ]; then
        WHY+="$stalled (stderr: $(grep -v 'failed a tile\|: fault ' "$CD/coord.err" | head -c 300 | tr '\n' '|')); "
        kill_hard "$c"
        kill_hard "$f"
        return
    fi
    local lj lf
    lj=$(grep -n 'worker w1 joined' "$CD/coord.err" | head -1 | cut -d: -f1)
    lf=$(grep -n 'worker evil-fail-[0-9]* failed a tile' "$CD/coord.err" | head -1 | cut -d: -f1)
    if [ -z "$lf" ]; then
        WHY+="the failing peer failed no tile: $(oneline "$CD/evil_failstay.out"); "
    elif [ -z "$lj" ] || [ "$lj" -gt "$lf" ]; then
        WHY+="(setup) the honest worker joined after the failer began to fail; "
    fi
    coord_finish "$c" coord 0 "$T_JOB" || return
    if ! wait_pid "$f" "$T_PEER"; then
        WHY+="the failing peer did not finish; "
        kill_hard "$f"
    fi
    check_same "$CD/out" "$REF/mid"
    grep -q 'worker evil-fail-[0-9]* is blocklisted' "$CD/coord.err" || WHY+="the failing worker was not blocklisted; "
    if read_farm "$CD/stats.json"; then
        farm_exact
        farm_is workers_blocklisted -ge 1
        farm_is images_failed -eq 0
        farm_is tile_errors -ge 1
    fi
    check_worker_logs "$CD"/w*.err
    INFO="failer: $(sed 's/^evil_peer: //' "$CD/evil_failstay.out" | head -1); tile_errors $(fs tile_errors); worker_faults $(fs worker_faults); fault lines $(count_lines ': fault [0-9]+ of 3' "$CD/coord.err")"
}

# 9. A worker's HELLO repeated before it says anything else (WORKER_HELLO_MS passed
# unanswered) is the same handshake: the coordinator answers WELCOME again and keeps the
# session; it used to drop the worker ("said HELLO again") and start a second one.
case_rehello() {
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --stats "$CD/stats.json" \
        --min-workers 2 -q -v "$OKSCENE"
    local c=$SPID
    start_proc evil_rehello "$PEER" "$EP" rehello
    local e=$SPID
    wait_pid "$e" "$T_PEER" || { WHY+="the peer did not finish; "; kill_hard "$e"; }
    grep -q 'rehello: two HELLOs, 2 WELCOMEs' "$CD/evil_rehello.out" ||
        WHY+="the peer did not get two WELCOMEs: $(oneline "$CD/evil_rehello.out"); "
    start_worker w1 -j 2
    start_worker w2 -j 1
    coord_finish "$c" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/ok"
    ! grep -q 'evil-rehello left: said HELLO again' "$CD/coord.err" ||
        WHY+="the repeated HELLO was taken for a reconnect; "
    if read_farm "$CD/stats.json"; then
        farm_is sessions -eq 3 # the peer's one, w1's, w2's
    fi
    check_worker_logs "$CD"/w*.err
    INFO="$(sed 's/^evil_peer: //' "$CD/evil_rehello.out"); sessions $(fs sessions)"
}

# ---- 10. a connection that meets itself ------------------------------------------
case_self_connect() {
    if ! netns_make; then
        INFO="skipped: cannot make a network namespace here (needs root and iproute2)"
        echo "skip: 10. a connection that meets itself: no network namespace here"
        return
    fi
    local a b
    a=$(netns_active_opens "$NS")
    start_proc w_self ip netns exec "$NS" "$BIN" worker --connect "tcp://127.0.0.1:$PORT;127.0.0.1:$PORT" -j 1 -v
    local w=$SPID
    sleep 2
    alive "$w" || {
        WHY+="the worker exited: $(oneline "$CD/w_self.err"); "
        return
    }
    b=$(netns_active_opens "$NS")
    stop_worker "$w"
    grep -q "met itself" "$CD/w_self.err" ||
        WHY+="no 'met itself' in its log: $(oneline "$CD/w_self.err"); "
    ! grep -q "unexpected HELLO" "$CD/w_self.err" ||
        WHY+="it received its own HELLOs (the connection to itself stayed); "
    # a connection made again every 25 ms is 80 in 2 s; a loop, thousands
    [ $((b - a)) -lt 200 ] || WHY+="$((b - a)) connection attempts in 2 s: connecting again in a loop; "
    INFO="$((b - a)) connection attempts in 2 s (its own namespace); meetings logged: $(grep -c 'met itself' "$CD/w_self.err")"
}

# ---- 11. the coordinator's loop stalls while a peer floods it and hangs up ------------
case_loop_stall() {
    [ -x "$FREEZE" ] || {
        WHY+="no $FREEZE (make tests); "
        return
    }
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --stats "$CD/stats.json" \
        -q -v "$OKSCENE"
    local c=$SPID f e i
    for i in $(seq 100); do # bound (or failed to), so the flood meets the I/O thread
        grep -q 'cannot bind' "$CD/coord.err" && break
        ss -Hltn "sport = :$PORT" 2>/dev/null | grep -q . && break
        sleep 0.05
    done
    start_proc freeze "$FREEZE" "$c" 6000
    f=$SPID
    for i in $(seq 100); do
        grep -q frozen "$CD/freeze.out" && break
        alive "$f" || break
        sleep 0.02
    done
    if ! grep -q frozen "$CD/freeze.out"; then
        wait_pid "$f" 5
        if [ "$RC" = 77 ]; then
            echo "note: 11: skipped: ptrace is not allowed here ($(oneline "$CD/freeze.err"))"
            INFO="skipped: no ptrace"
        else
            WHY+="(setup) the loop thread was not frozen: $(oneline "$CD/freeze.err"); "
        fi
        kill_hard "$c"
        return
    fi
    start_proc evil_flood "$PEER" "$EP" flood
    e=$SPID
    wait_pid "$e" "$T_PEER" || { WHY+="the peer did not finish; "; kill_hard "$e"; }
    wait_pid "$f" 20 || { WHY+="(setup) the freeze did not end; "; kill_hard "$f"; }
    sleep 0.5
    if ! alive "$c"; then
        kill_hard "$c"
        WHY+="the coordinator died (status $RC): $(grep -v 'fault\|flood' "$CD/coord.err" | tail -2 | tr '\n' '|'); "
        return
    fi
    start_worker w1 -j 2
    coord_finish "$c" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/ok"
    check_worker_logs "$CD"/w*.err
    INFO="$(sed 's/^evil_peer: //' "$CD/evil_flood.out"); $(grep -c . "$CD/freeze.out") freeze lines"
}

# ---- 12. the coordinator frozen past the workers' deadline -----------------------------
case_coord_stop() {
    local c t_stop
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --tile 32 --stats "$CD/stats.json" \
        "${LIVE[@]}" -q -v "$SC/big.xml"
    c=$SPID
    start_worker w1 -j 1
    start_worker w2 -j 1
    wait_working "$c" "the coordinator" || return
    kill -STOP "$c"
    t_stop=$(now_ms)
    while [ $(($(now_ms) - t_stop)) -lt "$FREEZE_MS" ]; do sleep 0.02; done
    kill -CONT "$c"
    alive "$c" || WHY+="the job ended while the coordinator was frozen: make it bigger; "
    coord_finish "$c" coord 0 "$T_JOB" || return
    check_same "$CD/out" "$REF/big"
    local w
    for w in w1 w2; do
        grep -q "worker $w: session ended (the coordinator went silent)" "$CD/$w.err" ||
            WHY+="$w did not end its session: $(oneline "$CD/$w.err"); "
        grep -q "worker $w: connecting to $EP again" "$CD/$w.err" ||
            WHY+="$w did not make a new connection: $(oneline "$CD/$w.err"); "
    done
    if read_farm "$CD/stats.json"; then
        farm_exact
        farm_is duplicates_differing -eq 0
        farm_is violations -eq 0
        farm_is sessions -eq 4
    fi
    check_worker_logs "$CD"/w*.err
    INFO="frozen ${FREEZE_MS} ms; tiles_requeued $(fs tiles_requeued); results_dropped $(fs results_dropped); sessions $(fs sessions)"
}

echo "== faults over tcp://127.0.0.1 ($(nproc 2>/dev/null || echo ?) cores, time scale x$SCALE, peer $PEER)"
run_case "1. $KILLS SIGKILLs of workers at random moments: every job exits 0, identical, no tile lost or doubled" case_sigkill
run_case "2. a worker frozen (SIGSTOP) past the deadline, then SIGCONT: identical, no fault, it keeps its session and works on" case_sigstop
run_case "3. kill -9 of the coordinator mid-job, --resume: written images kept, journal tiles restored, identical" case_resume
run_case "4. every hostile peer mode beside an honest worker: exit 0, identical, faults and a blocklisting logged, RSS bounded" case_hostile
run_case "5. a tile failing on three workers: its image fails in one line, the other is identical, exit 1" case_tile_fail
run_case "6. CURVE keys and the allow-list: refused workers exit 1 in one line, the allowed one renders; plain-text rules" case_keys
run_case "7. a worker never opens a path from a scene (../canary.ply, an absolute path): ERROR, and it keeps running" case_no_paths
run_case "8. a worker failing every tile and staying beside an honest one: the honest one keeps working, the job ends" case_failstay
run_case "9. a HELLO repeated before anything else: the same handshake, one session, no reconnect" case_rehello
run_case "10. a worker's connection that meets itself is dropped: no talking to itself, no loop" case_self_connect
run_case "11. the coordinator's loop thread frozen while a peer floods it and hangs up: it stays up, the job ends" case_loop_stall
run_case "12. the coordinator frozen (SIGSTOP) past the workers' deadline: they reconnect, the job ends, identical" case_coord_stop

procs_summary

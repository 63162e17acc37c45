#!/usr/bin/env bash
# tests/e2e_farm.sh: the distributed mode (tessera coordinator + tessera worker
# over TCP on 127.0.0.1), end to end, with real processes. Every image is
# compared byte for byte (cmp) with `tessera render` of the same scene, which
# runs the same coordinator and worker code over inproc:// in one process.
#
#   1. two workers (-j 1) started BEFORE the coordinator render a multi-scene
#      job; the coordinator exits 0; the workers keep serving after the job and
#      exit 0 within 5 s on SIGTERM (one) and SIGINT (the other); a worker's
#      scene loader thread for scenes that come while it renders runs at
#      nice 10, the one for scenes that come while it is idle and its render
#      thread at 0;
#   2. workers started AFTER the coordinator (which waits for them): the same;
#   3. a second worker joins mid-render: the --status file shows progress
#      between 0 and the total before it starts, and later workers == 2;
#   4. the same bytes across modes and parameters: render --tile 8/32/100 with
#      -j 1/2, coordinator --tile 16 with one worker and with two; the cheap
#      8- and 16-pixel tiles went out in spans (--stats: fewer leases than
#      tiles), the 100-pixel ones one by one;
#   5. one of two workers is killed with SIGKILL mid-render: the coordinator
#      still finishes (after the worker timeout, about 10 s), same bytes;
#   6. a worker with --cache DIR: DIR then holds only files named by 64 hex
#      digits + ".blob", exactly the BLAKE2b-256 of the scene XMLs and their PLY
#      files, each holding those bytes; decoy files named like the scenes' PLY
#      paths in the worker's working folder are never read; a second job on the
#      same worker, and a third on a restarted worker with the same DIR (which
#      fetches nothing again), render the same bytes; then one blob file is
#      damaged (bytes overwritten in place) and a fourth job on a new worker with
#      that DIR renders the same bytes: it logs "fetching again", and the file
#      holds the right bytes afterwards;
#   7. a worker pointed at a port where nothing listens, the coordinator
#      started there seconds later: the job completes;
#   8. a bad scene among good ones (a parse error, a missing PLY, a missing
#      file): exit 2, one line on stderr naming the file, the good scenes'
#      images written and identical; only bad scenes: exit 2 without waiting;
#   9. --min-workers 2: no tile before the second worker;
#  10. a worker with --patience 2 on a dead port: in its first second it
#      tries to connect more than 15 times a second, past its patience fewer
#      than 8 (2-4 expected), and logs so once; a coordinator started then gets
#      it and the job completes; once that coordinator is gone it tries quickly
#      again, and a second coordinator's job completes too. The worker and its
#      coordinators run in a network namespace of the case's own, whose count of
#      connection attempts (/proc/net/snmp ActiveOpens) is the worker's alone;
#      skipped, with a note, where the case cannot make one.
# Every process started is killed on exit, even on failure; every wait is
# bounded. Each case gets a random port below the kernel's ephemeral range on
# 127.0.0.1 (so a connecting worker can never end up connected to itself) and
# is retried on another port if the coordinator cannot bind.
#
# Scenes: the project's (scenes/, tests/data/ok_scene.xml) and, when
# ../shared (or $TESSERA_SHARED) exists, a few HW1/HW2 scenes; two larger
# copies of showcase and cornell_knot are generated here for the mid-render
# cases.
#
# Run from the repository root: TESSERA_BIN=build/asan/bin/tessera tests/e2e_farm.sh
# Environment: TESSERA_BIN (default bin/tessera), TESSERA_SHARED (default ../shared),
# TESSERA_FARM_CASES (e.g. "3 5": run only those cases; default all).
# Any sanitizer report on the stderr of any process fails the case that ran it.
# Prints one line per case and a summary; exits 1 if any case failed.
# shellcheck disable=SC2317  # functions reached through traps and run_case "$fn"
set -u

BIN=${TESSERA_BIN:-bin/tessera}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_farm: no tessera binary at '${TESSERA_BIN:-bin/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
if [ ! -f scenes/showcase.xml ] || [ ! -f tests/data/ok_scene.xml ]; then
    echo "e2e_farm: run me from the repository root (scenes/showcase.xml not found)"
    exit 1
fi
if [ ! -f scenes/meshes/knot.ply ]; then
    echo "e2e_farm: scenes/meshes/knot.ply is missing (run make)"
    exit 1
fi

# Sanitizer builds run several times slower: every bound but the 5 s stop
# limit (a promise of the worker) is multiplied by SCALE.
SCALE=1
if grep -qa '__asan_init' "$BIN" 2>/dev/null; then
    SCALE=5
fi
T_RENDER=$((60 * SCALE)) # one `tessera render` or one coordinator job
T_STOP=5                 # a worker's exit after SIGTERM / SIGINT
T_START=$((10 * SCALE))  # a coordinator's first status file
# Liveness timeout of the protocol (COORD_TIMEOUT_MS): a worker that vanished
# gives back its tiles after this long.
WORKER_TIMEOUT_S=10

SHARED=${TESSERA_SHARED:-../shared}

PROCS_NAME=e2e_farm
PROCS_CASES=${TESSERA_FARM_CASES:-}
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"


# images_of SCENE...: the ImageName of every camera, one a line.
images_of() {
    local s
    for s in "$@"; do
        sed -n 's:.*<ImageName>[[:space:]]*\([^<[:space:]]*\)[[:space:]]*</ImageName>.*:\1:p' "$s"
    done
}


# ---- scenes ---------------------------------------------------------------
PROJECT_SCENES=(scenes/quick.xml scenes/showcase.xml scenes/cornell_knot.xml tests/data/ok_scene.xml)
SHARED_SCENES=()
if [ -d "$SHARED/scenes" ]; then
    for s in hw1/inputs/simple.xml hw1/inputs/cornellbox_recursive.xml hw2/inputs/spheres.xml \
        hw2/inputs/metal_glass_plates.xml hw2/inputs/grass/grass_desert.xml; do
        if [ -f "$SHARED/scenes/$s" ]; then
            SHARED_SCENES+=("$SHARED/scenes/$s")
        else
            echo "skip: $SHARED/scenes/$s absent"
        fi
    done
else
    echo "skip: $SHARED absent (only the project's scenes are used)"
fi
MULTI=("${PROJECT_SCENES[@]}" "${SHARED_SCENES[@]}")
TILESET=(scenes/quick.xml scenes/cornell_knot.xml tests/data/ok_scene.xml)
CACHESET=(scenes/quick.xml scenes/showcase.xml scenes/cornell_knot.xml tests/data/ok_scene.xml)
for s in "${SHARED_SCENES[@]}"; do
    case "$s" in
    */simple.xml | */hw2/inputs/spheres.xml) TILESET+=("$s") ;;
    */grass_desert.xml) CACHESET+=("$s") ;;
    esac
done
QUICKSET=(scenes/quick.xml tests/data/ok_scene.xml scenes/cornell_knot.xml)

# Larger copies of two project scenes (same aspect ratios, same meshes through
# a link to scenes/meshes) so that one worker at -j 1 needs a few seconds.
mkdir -p "$TMP/slow"
ln -s "$PWD/scenes/meshes" "$TMP/slow/meshes"
sed -e 's|<ImageResolution>1280 720</ImageResolution>|<ImageResolution>1920 1080</ImageResolution>|' \
    -e 's|<ImageName>showcase.png</ImageName>|<ImageName>farm_showcase.png</ImageName>|' \
    scenes/showcase.xml >"$TMP/slow/farm_showcase.xml"
sed -e 's|<ImageResolution>800 800</ImageResolution>|<ImageResolution>1200 1200</ImageResolution>|' \
    -e 's|<ImageName>cornell_knot.png</ImageName>|<ImageName>farm_knot.png</ImageName>|' \
    scenes/cornell_knot.xml >"$TMP/slow/farm_knot.xml"
SLOW=("$TMP/slow/farm_showcase.xml" "$TMP/slow/farm_knot.xml")
for s in "${SLOW[@]}"; do
    if ! grep -q '<ImageName>farm_' "$s" || ! grep -Eq '<ImageResolution>(1920 1080|1200 1200)<' "$s"; then
        echo "note: $(basename "$s"): the project scene changed; the mid-render cases may be short"
    fi
done

echo "== reference: tessera render of every scene ($BIN)"
REF="$TMP/ref"
CD="$TMP/refcase"
mkdir -p "$CD"
WHY=""
t0=$(now_ms)
start_proc render "$BIN" render -q -o "$REF" "${MULTI[@]}" "${SLOW[@]}"
if ! wait_pid "$SPID" "$T_RENDER"; then
    WHY+="render did not finish within $T_RENDER s; "
    kill_hard "$SPID"
elif [ "$RC" -ne 0 ]; then
    WHY+="render exit status $RC (stderr: $(oneline "$CD/render.err")); "
fi
# shellcheck disable=SC2046
check_same "$REF" "$REF" $(images_of "${MULTI[@]}" "${SLOW[@]}")
check_sanitizers "$CD"
report "reference render of ${#MULTI[@]} scenes + 2 generated [$(since "$t0") s]"
if [ -n "$WHY" ]; then
    echo "e2e_farm: no reference images, nothing to compare with"
    exit 1
fi

# ---- the cases ------------------------------------------------------------

CASE1_S="?"
case_workers_first() {
    local w1 w2 c t0
    start_worker w1 -j 1
    w1=$SPID
    start_worker w2 -j 1
    w2=$SPID
    sleep 0.5
    alive "$w1" && alive "$w2" || WHY+="a worker exited while waiting for the coordinator; "
    t0=$(now_ms)
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" -q -v "${MULTI[@]}"
    c=$SPID
    coord_finish "$c" coord 0 "$T_RENDER" || return
    CASE1_S=$(since "$t0")
    # shellcheck disable=SC2046
    check_same "$CD/out" "$REF" $(images_of "${MULTI[@]}")
    grep -q 'w1' "$CD/coord.err" && grep -q 'w2' "$CD/coord.err" ||
        WHY+="the coordinator did not log both workers (stderr: $(oneline "$CD/coord.err")); "
    # a standalone worker warms up before it connects (worker_opts.warm)
    grep -q 'worker w1: warmed up in [0-9.]* ms' "$CD/w1.err" ||
        WHY+="worker w1 did not log its warm-up (stderr: $(oneline "$CD/w1.err")); "
    # the loader of scenes that come while tiles render runs niced below the
    # render threads, the one for scenes that come while nothing renders does
    # not (worker.h, WORKER_LOADER_NICE): thread names and nice values from /proc
    local t comm nice load_nice="" fg_nice="" render_nice=""
    for t in /proc/"$w1"/task/*; do
        comm=$(cat "$t/comm" 2>/dev/null) || continue
        nice=$(sed 's/^.*) //' "$t/stat" 2>/dev/null | awk '{print $17}')
        case "$comm" in
        tessera-load) load_nice+="$nice " ;;
        tessera-load-fg) fg_nice+="$nice " ;;
        tessera-render) render_nice+="$nice " ;;
        esac
    done
    [ "$load_nice" = "10 " ] || WHY+="worker w1's loader thread nice is '$load_nice', not '10'; "
    [ "$fg_nice" = "0 " ] || WHY+="worker w1's foreground loader thread nice is '$fg_nice', not '0'; "
    [ "$render_nice" = "0 " ] || WHY+="worker w1's render thread nice is '$render_nice', not '0'; "
    # the workers serve jobs until stopped: still there after the job
    sleep 1.5
    alive "$w1" || WHY+="worker w1 exited after the job; "
    alive "$w2" || WHY+="worker w2 exited after the job; "
    local s1 s2
    stop_worker "$w1" TERM
    s1=$STOP_S
    stop_worker "$w2" INT
    s2=$STOP_S
    check_worker_logs "$CD"/w*.err
    INFO="job wall time ${CASE1_S} s; SIGTERM exit ${s1} s, SIGINT exit ${s2} s"
}

case_workers_after() {
    local c
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --status "$CD/status.json" -q -v \
        "${MULTI[@]}"
    c=$SPID
    if ! wait_status "$CD/status.json" "$c" "$T_START" 'true'; then
        alive "$c" || { coord_finish "$c" coord 0 1; return; }
        WHY+="no status file within $T_START s; "
    fi
    sleep 1
    if ! alive "$c"; then
        WHY+="the coordinator did not wait for workers; "
        coord_finish "$c" coord 0 1
        return
    fi
    read_status "$CD/status.json" && [ "$ST_DONE" -eq 0 ] && [ "$ST_WORKERS" -eq 0 ] ||
        WHY+="status without workers: tiles_done ${ST_DONE:-?}, workers ${ST_WORKERS:-?}; "
    [ -z "$(ls -A "$CD/out" 2>/dev/null)" ] || WHY+="files written before any worker came; "
    start_worker w1 -j 1
    start_worker w2 -j 1
    coord_finish "$c" coord 0 "$T_RENDER" || return
    # shellcheck disable=SC2046
    check_same "$CD/out" "$REF" $(images_of "${MULTI[@]}")
    read_status "$CD/status.json" && [ "$ST_FINISHED" = true ] && [ "$ST_DONE" -eq "$ST_TOTAL" ] ||
        WHY+="final status not finished: $(oneline "$CD/status.json"); "
    check_worker_logs "$CD"/w*.err
}

case_join_mid_render() {
    local c st="$CD/status.json" maxw=0 last=0 total="" at_join=""
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --status "$st" -q -v "${SLOW[@]}"
    c=$SPID
    start_worker w1 -j 1
    # shellcheck disable=SC2016  # the condition is evaluated by wait_status
    if ! wait_status "$st" "$c" "$T_RENDER" '[ "$ST_DONE" -gt 0 ] && [ "$ST_DONE" -lt "$ST_TOTAL" ]'; then
        if ! alive "$c"; then
            coord_finish "$c" coord 0 1 || return
            WHY+="the job ended before the status showed progress in (0, total): make it bigger; "
        else
            WHY+="no progress in the status within $T_RENDER s: $(oneline "$st"); "
        fi
        return
    fi
    at_join="$ST_DONE/$ST_TOTAL"
    total=$ST_TOTAL
    start_worker w2 -j 1
    local deadline=$(($(now_ms) + T_RENDER * 1000)) polls=0
    while alive "$c" && [ "$(now_ms)" -lt "$deadline" ]; do
        if read_status "$st"; then
            polls=$((polls + 1))
            [ "$ST_WORKERS" -gt "$maxw" ] && maxw=$ST_WORKERS
            [ "$ST_DONE" -lt "$last" ] && WHY+="tiles_done went back from $last to $ST_DONE; "
            [ "$ST_TOTAL" = "$total" ] || WHY+="tiles_total changed from $total to $ST_TOTAL; "
            last=$ST_DONE
        fi
        sleep 0.05
    done
    coord_finish "$c" coord 0 "$T_RENDER" || return
    if read_status "$st"; then
        [ "$ST_WORKERS" -gt "$maxw" ] && maxw=$ST_WORKERS
        [ "$ST_FINISHED" = true ] && [ "$ST_DONE" -eq "$ST_TOTAL" ] ||
            WHY+="final status not finished: $(oneline "$st"); "
    fi
    [ "$maxw" -eq 2 ] || WHY+="the status never showed workers == 2 (at most $maxw); "
    # shellcheck disable=SC2046
    check_same "$CD/out" "$REF" $(images_of "${SLOW[@]}")
    check_worker_logs "$CD"/w*.err
    INFO="second worker joined at $at_join tiles; status showed up to $maxw workers"
}

# --min-workers 2 with one worker in: the job waits (status: one worker, no tile done,
# for a second); the second worker starts it, both render, and the images are the same.
case_min_workers() {
    local c st="$CD/status.json" waited=""
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --status "$st" -q -v \
        --min-workers 2 --stats "$CD/mw.json" "${TILESET[@]}"
    c=$SPID
    start_worker w1 -j 1
    # shellcheck disable=SC2016  # the condition is evaluated by wait_status
    if ! wait_status "$st" "$c" "$T_RENDER" '[ "$ST_WORKERS" -eq 1 ]'; then
        WHY+="the status never showed the first worker: $(oneline "$st"); "
        kill_hard "$c"
        return
    fi
    sleep 1
    if ! alive "$c"; then
        WHY+="the coordinator ended with one worker of --min-workers 2; "
        return
    fi
    if read_status "$st"; then
        [ "$ST_DONE" -eq 0 ] || WHY+="$ST_DONE tiles done with one worker of --min-workers 2; "
        [ "$ST_WORKERS" -eq 1 ] || WHY+="the status shows $ST_WORKERS workers, not 1; "
        waited="tiles_done $ST_DONE with $ST_WORKERS worker after 1 s"
    else
        WHY+="no status while waiting; "
    fi
    start_worker w2 -j 1
    coord_finish "$c" coord 0 "$T_RENDER" || return
    # shellcheck disable=SC2046
    check_same "$CD/out" "$REF" $(images_of "${TILESET[@]}")
    check_worker_logs "$CD"/w*.err
    if read_farm "$CD/mw.json"; then
        farm_is sessions -eq 2
        farm_is tiles_rendered -eq "$(fs tiles_total)"
    fi
    INFO="$waited; then $(fs leases) leases"
}

# expect_spans WHAT: appends to WHY unless the last read_farm shows fewer leases than
# tiles (cheap tiles went out in spans); WHAT names the run.
expect_spans() {
    [ "$(fs leases)" -lt "$(fs tiles_rendered)" ] ||
        WHY+="$1: $(fs leases) leases for $(fs tiles_rendered) tiles, no spans; "
}

case_modes() {
    local t j c w names spans=""
    names=$(images_of "${TILESET[@]}")
    for t in 8 32 100; do
        for j in 1 2; do
            start_proc "render_t${t}_j$j" "$BIN" render -q -j "$j" --tile "$t" -o "$CD/r_t${t}_j$j" \
                --stats "$CD/r_t${t}_j$j.json" "${TILESET[@]}"
            if ! wait_pid "$SPID" "$T_RENDER"; then
                WHY+="render --tile $t -j $j did not finish; "
                kill_hard "$SPID"
                continue
            fi
            [ "$RC" -eq 0 ] || WHY+="render --tile $t -j $j exit status $RC; "
            local before=$WHY
            # shellcheck disable=SC2086
            check_same "$CD/r_t${t}_j$j" "$REF" $names
            [ "$WHY" = "$before" ] || WHY+="(those from render --tile $t -j $j); "
            # 8-pixel tiles are cheap: leased in spans of several (jobs.h)
            read_farm "$CD/r_t${t}_j$j.json" || continue
            # one worker builds each scene once: none is dropped from its cache and
            # built again while its tiles wait (worker/cache.h)
            farm_is scene_loads -eq "${#TILESET[@]}"
            if [ "$t" = 8 ]; then
                expect_spans "render --tile 8 -j $j"
            fi
            spans+=" t$t/j$j $(fs leases)/$(fs tiles_rendered)"
        done
    done
    # coordinator --tile 16: one worker at -j 2, then two at -j 1
    for w in 1 2; do
        start_proc "coord$w" "$BIN" coordinator --bind "$EP" --tile 16 -o "$CD/c$w" -q -v \
            --stats "$CD/c$w.json" "${TILESET[@]}"
        c=$SPID
        if [ "$w" = 1 ]; then
            start_worker w1a -j 2
        else
            start_worker w2a -j 1
            start_worker w2b -j 1
        fi
        coord_finish "$c" "coord$w" 0 "$T_RENDER" || return
        local before=$WHY
        # shellcheck disable=SC2086
        check_same "$CD/c$w" "$REF" $names
        [ "$WHY" = "$before" ] || WHY+="(those from the coordinator with $w worker(s)); "
        if read_farm "$CD/c$w.json"; then
            expect_spans "coordinator --tile 16, $w worker(s)"
            spans+=" farm$w $(fs leases)/$(fs tiles_rendered)"
        fi
        # this job's workers go before the next coordinator takes the port
        stop_case_procs
    done
    check_worker_logs "$CD"/w*.err
    INFO="${#TILESET[@]} scenes, 6 renders, 2 farm jobs; leases/tiles:$spans"
}

case_kill_worker() {
    local c w1 w2 st="$CD/status.json" t_kill at_kill
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" --status "$st" -q -v "${SLOW[@]}"
    c=$SPID
    start_worker w1 -j 1
    w1=$SPID
    start_worker w2 -j 1
    w2=$SPID
    # shellcheck disable=SC2016  # the condition is evaluated by wait_status
    if ! wait_status "$st" "$c" "$T_RENDER" '[ "$ST_DONE" -gt 0 ] && [ "$ST_DONE" -lt "$ST_TOTAL" ]'; then
        if ! alive "$c"; then
            coord_finish "$c" coord 0 1 || return
            WHY+="the job ended before a worker could be killed mid-render: make it bigger; "
        else
            WHY+="no progress in the status within $T_RENDER s: $(oneline "$st"); "
        fi
        return
    fi
    at_kill="$ST_DONE/$ST_TOTAL"
    kill -KILL "$w1"
    wait "$w1" 2>/dev/null # at once: bash reports "Killed" for a job reaped later
    RC=$?
    forget_pid "$w1"
    [ "$RC" = 137 ] || WHY+="the killed worker's status is $RC, expected 137; "
    t_kill=$(now_ms)
    coord_finish "$c" coord 0 $((WORKER_TIMEOUT_S + T_RENDER)) || return
    local after
    after=$(since "$t_kill")
    # shellcheck disable=SC2046
    check_same "$CD/out" "$REF" $(images_of "${SLOW[@]}")
    alive "$w2" || WHY+="the surviving worker exited; "
    check_worker_logs "$CD"/w*.err
    local left
    left=$(grep -m1 'w1 left' "$CD/coord.err" | sed 's/^tessera: //')
    INFO="killed w1 at $at_kill tiles; finished ${after} s after the kill${left:+; $left}"
}

# blob_check DIR SCENE...: DIR holds exactly the blobs of SCENE... (the
# BLAKE2b-256 of each XML and each PLY file it names), each with those bytes.
blob_check() {
    local dir=$1 bad
    shift
    local e n
    if [ ! -d "$dir" ]; then
        WHY+="no cache folder $dir; "
        return
    fi
    bad=""
    for e in "$dir"/* "$dir"/.*; do
        n=${e##*/}
        case "$n" in . | .. | '*' | '.*') continue ;; esac
        [[ $n =~ ^[0-9a-f]{64}\.blob$ ]] && [ -f "$e" ] && [ ! -L "$e" ] || bad+="$n "
    done
    [ -z "$bad" ] || WHY+="cache holds other entries: ${bad:0:200}; "
    if ! command -v python3 >/dev/null 2>&1; then
        INFO+="no python3: blob hashes not checked"
        return
    fi
    local out
    if ! out=$(python3 - "$dir" "$@" 2>&1 <<'PY'
import hashlib, os, re, sys
d, scenes = sys.argv[1], sys.argv[2:]
def h(p):
    with open(p, "rb") as f:
        return hashlib.blake2b(f.read(), digest_size=32).hexdigest()
want = {}
for s in scenes:
    want[h(s)] = s
    text = open(s, encoding="utf-8", errors="replace").read()
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    for ply in re.findall(r'plyFile\s*=\s*"([^"]*)"', text):
        p = ply if os.path.isabs(ply) else os.path.join(os.path.dirname(s), ply)
        want[h(p)] = p
have = {n[:-5] for n in os.listdir(d) if n.endswith(".blob")}
missing = sorted(want[k] for k in set(want) - have)
extra = sorted(have - set(want))
errs = []
if missing:
    errs.append("no blob for " + ", ".join(missing[:3]))
if extra:
    errs.append("blobs of nothing in the scenes: " + ", ".join(e[:12] for e in extra[:3]))
for n in have:
    if h(os.path.join(d, n + ".blob")) != n:
        errs.append("blob %s... does not hold the bytes of its hash" % n[:12])
        break
if errs:
    print("; ".join(errs))
    sys.exit(1)
print(len(have))
PY
    ); then
        WHY+="$out; "
    else
        INFO+="$out blobs"
    fi
}

# s_cache_job N WHAT (in case_cache): job N of CACHESET into $CD/outN on the worker
# running; 0 when the coordinator exited 0 (the images then checked, WHAT naming
# the job in a difference).
s_cache_job() {
    start_proc "coord$1" "$BIN" coordinator --bind "$EP" -o "$CD/out$1" -q -v "${CACHESET[@]}"
    coord_finish "$SPID" "coord$1" 0 "$T_RENDER" || return 1
    local before=$WHY
    # shellcheck disable=SC2046 # image names: one word each
    check_same "$CD/out$1" "$REF" $(images_of "${CACHESET[@]}")
    [ "$WHY" = "$before" ] || WHY+="(those of job $1, $2); "
    return 0
}

case_cache() {
    local c w names snap1 snap2 cache="$CD/cache" wd="$CD/wcwd"
    names=$(images_of "${CACHESET[@]}")
    # Decoys under the scenes' relative PLY names in the worker's folder: a
    # worker that opened a path from a scene would read these.
    mkdir -p "$wd/meshes" "$wd/grass_ply_ply"
    for f in meshes/knot.ply meshes/blob.ply ok_tetra.ply grass_ply_ply/mesh_1.ply; do
        printf 'ply\nformat ascii 1.0\nelement vertex 1\nend_header\n' >"$wd/$f"
    done
    local decoys
    decoys=$(cd "$wd" && find . | sort)
    # job 1 and job 2 on one worker (the coordinator restarted on the same port)
    PROC_CWD=$wd
    start_worker wa -j 2 --cache "$cache"
    PROC_CWD=""
    w=$SPID
    for job in 1 2; do
        start_proc "coord$job" "$BIN" coordinator --bind "$EP" -o "$CD/out$job" -q -v "${CACHESET[@]}"
        c=$SPID
        coord_finish "$c" "coord$job" 0 "$T_RENDER" || break
        local before=$WHY
        # shellcheck disable=SC2086
        check_same "$CD/out$job" "$REF" $names
        [ "$WHY" = "$before" ] || WHY+="(those of job $job); "
        if [ "$job" = 1 ]; then
            blob_check "$cache" "${CACHESET[@]}"
            snap1=$(cd "$cache" && stat -c '%n %i %s %Y' -- * 2>/dev/null | sort)
        fi
    done
    stop_worker "$w" TERM
    [ "$BIND_FAILED" = 1 ] && return
    [ -n "$WHY" ] && return
    # job 3 on a new worker with the same cache: nothing fetched again
    PROC_CWD=$wd
    start_worker wb -j 2 --cache "$cache"
    PROC_CWD=""
    local wb=$SPID
    if s_cache_job 3 "restarted worker"; then
        snap2=$(cd "$cache" && stat -c '%n %i %s %Y' -- * 2>/dev/null | sort)
        [ "$snap1" = "$snap2" ] || WHY+="the restarted worker rewrote its cache (fetched again?); "
    fi
    # job 4: a blob damaged on disk is found out by the loader, fetched again, rewritten
    if [ -z "$WHY" ]; then
        stop_worker "$wb" TERM
        local victim
        victim=$(find "$cache" -name '*.blob' -printf '%s %p\n' | sort -n | tail -1 | cut -d' ' -f2)
        printf 'damaged' | dd of="$victim" bs=1 seek=100 conv=notrunc status=none
        PROC_CWD=$wd
        start_worker wc -j 2 --cache "$cache"
        PROC_CWD=""
        if s_cache_job 4 "a blob damaged on disk"; then
            grep -q "worker wc: fetching again" "$CD/wc.err" ||
                WHY+="the damaged blob was not fetched again: $(oneline "$CD/wc.err"); "
            INFO+="; after job 4: "
            blob_check "$cache" "${CACHESET[@]}"
        fi
    fi
    [ "$decoys" = "$(cd "$wd" && find . | sort)" ] || WHY+="files appeared in the worker's folder; "
    check_worker_logs "$CD"/w*.err
}

case_reconnect() {
    local c w
    port_listened "$PORT" && WHY+="port $PORT is in use already; "
    start_worker w1 -j 2
    w=$SPID
    sleep 3
    alive "$w" || { WHY+="the worker exited with nothing to connect to (status: $(wait "$w"; echo $?)); "; return; }
    start_proc coord "$BIN" coordinator --bind "$EP" -o "$CD/out" -q -v "${QUICKSET[@]}"
    c=$SPID
    local t0
    t0=$(now_ms)
    coord_finish "$c" coord 0 "$T_RENDER" || return
    # shellcheck disable=SC2046
    check_same "$CD/out" "$REF" $(images_of "${QUICKSET[@]}")
    check_worker_logs "$CD"/w*.err
    INFO="job done $(since "$t0") s after the coordinator started"
}

# active_opens: the kernel's count of TCP connection attempts so far.
# attempts_per_s SECONDS: connection attempts a second in $NS over the next SECONDS.
attempts_per_s() {
    local a b
    a=$(netns_active_opens "$NS")
    sleep "$1"
    b=$(netns_active_opens "$NS")
    echo $(((b - a) / $1))
}

# The worker and its coordinators run in a network namespace of the case's own, so the
# connection attempts counted there are the worker's, whatever else runs on the machine.
case_patience() {
    local w quick patient again n
    if ! netns_make; then
        INFO="skipped: cannot make a network namespace here (needs root and iproute2)"
        echo "skip: 10. patience: cannot make a network namespace here (needs root and iproute2)"
        return
    fi
    local in_ns=(ip netns exec "$NS")
    start_proc w1 "${in_ns[@]}" "$BIN" worker --connect "$EP" --name w1 -v -j 2 --patience 2
    w=$SPID
    sleep 0.2
    quick=$(attempts_per_s 1)
    sleep 1.3
    patient=$(attempts_per_s 2)
    alive "$w" || { WHY+="the worker exited with nothing to connect to; "; return; }
    [ "$quick" -gt 15 ] || WHY+="$quick connection attempts a second before its patience ran out, expected over 15; "
    [ "$patient" -lt 8 ] || WHY+="$patient connection attempts a second after its patience ran out, expected under 8; "
    start_proc coord1 "${in_ns[@]}" "$BIN" coordinator --bind "$EP" -o "$CD/out1" -q "${QUICKSET[@]}"
    coord_finish "$SPID" coord1 0 "$T_RENDER" || return
    # shellcheck disable=SC2046
    check_same "$CD/out1" "$REF" $(images_of "${QUICKSET[@]}")
    again=$(attempts_per_s 1)
    [ "$again" -gt 15 ] || WHY+="$again connection attempts a second once its coordinator was gone, expected over 15; "
    start_proc coord2 "${in_ns[@]}" "$BIN" coordinator --bind "$EP" -o "$CD/out2" -q "${QUICKSET[@]}"
    coord_finish "$SPID" coord2 0 "$T_RENDER" || return
    # shellcheck disable=SC2046
    check_same "$CD/out2" "$REF" $(images_of "${QUICKSET[@]}")
    n=$(grep -c 'for a while: trying every' "$CD/w1.err")
    [ "$n" -eq 1 ] || WHY+="the worker logged its patience $n times, expected once; "
    stop_worker "$w" TERM
    check_worker_logs "$CD"/w*.err
    INFO="attempts a second (its own, in its own namespace): $quick quick, $patient patient, $again after a job"
}

# bad_run LOG BAD GOOD...: a coordinator with GOOD scenes and BAD among them.
bad_run() {
    local log=$1 bad=$2 c n
    shift 2
    start_proc "$log" "$BIN" coordinator --bind "$EP" -o "$CD/$log" -q "$1" "$bad" "${@:2}"
    c=$SPID
    coord_finish "$c" "$log" 2 "$T_RENDER"
    [ "$BIND_FAILED" = 1 ] && return
    n=$(awk 'END { print NR }' "$CD/$log.err")
    [ "$n" -eq 1 ] || WHY+="$log: $n lines on stderr, expected 1 ($(oneline "$CD/$log.err")); "
    grep -Fq -- "$bad" "$CD/$log.err" || WHY+="$log: the error does not name $bad ($(oneline "$CD/$log.err")); "
    grep -q '^tessera: ' "$CD/$log.err" || WHY+="$log: the error does not start 'tessera: '; "
    local before=$WHY
    # shellcheck disable=SC2046
    check_same "$CD/$log" "$REF" $(images_of "$@")
    [ "$WHY" = "$before" ] || WHY+="(with $bad); "
}

case_bad_scene() {
    local w
    start_worker w1 -j 2
    w=$SPID
    bad_run bad_parse tests/data/bad_material_ref.xml tests/data/ok_scene.xml scenes/quick.xml
    [ "$BIND_FAILED" = 1 ] && return
    bad_run bad_ply tests/data/ply_missing.xml scenes/quick.xml tests/data/ok_scene.xml
    [ "$BIND_FAILED" = 1 ] && return
    bad_run bad_nofile "$CD/no_such_scene.xml" tests/data/ok_scene.xml scenes/quick.xml
    [ "$BIND_FAILED" = 1 ] && return
    alive "$w" || WHY+="the worker exited after jobs with bad scenes; "
    stop_worker "$w" TERM
    # nothing good to render, no worker: exit 2 at once rather than wait
    start_proc bad_only "$BIN" coordinator --bind "$EP" -o "$CD/bad_only" -q tests/data/bad_material_ref.xml
    coord_finish "$SPID" bad_only 2 "$((5 * SCALE))"
    [ -z "$(find "$CD/bad_only" -type f 2>/dev/null)" ] || WHY+="files written for bad scenes only; "
}

echo "== farm over tcp://127.0.0.1 ($(nproc 2>/dev/null || echo ?) cores, time scale x$SCALE)"
run_case "1. two workers started before the coordinator: ${#MULTI[@]} scenes identical to render, workers stay, exit 0 on SIGTERM and SIGINT" case_workers_first
run_case "2. workers started after the coordinator, which waits: identical to render" case_workers_after
run_case "3. a worker joining mid-render: status shows progress, then workers == 2; identical" case_join_mid_render
run_case "4. identical across render --tile 8/32/100 x -j 1/2 and coordinator --tile 16 with 1 and 2 workers (spans of cheap tiles)" case_modes
run_case "5. one of two workers SIGKILLed mid-render: the job still finishes, identical" case_kill_worker
run_case "6. worker --cache DIR: only <64 hex>.blob files, no scene path used; jobs 2-4 identical, a damaged blob fetched again" case_cache
run_case "7. worker started first on a dead port, coordinator later: the job completes" case_reconnect
run_case "8. a bad scene among good ones: exit 2, one line naming it, good images identical" case_bad_scene
run_case "9. --min-workers 2: no tile goes out with one worker in; the second starts the job; identical" case_min_workers
run_case "10. a worker past --patience tries 2-4 times a second, not 40, then joins; quick again after the job" case_patience

echo "case 1 wall time (coordinator start to exit): ${CASE1_S} s"
procs_summary

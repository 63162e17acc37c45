#!/usr/bin/env bash
# tests/e2e_serve.sh: `tessera serve` and its clients, end to end, with real processes,
# real sockets and real files.
#
#   1. A service and two workers: `tessera submit --wait` renders two scenes into -o,
#      byte-identical to `tessera render`; the job id is the last line of stdout; the
#      same scenes submitted again send no blob; `tessera jobs --json` lists both, done.
#   2. One worker, three jobs at two priorities: a still submitted at priority 5 after
#      a 48-frame animation at 0 is done while the animation is not; a paused job
#      takes no new tiles (its images stay put) and ends once resumed; a cancelled job
#      is cancelled and keeps what it wrote; every image byte-identical to render.
#   3. kill -9 the service in the middle of a job, start it again on the same --data:
#      the job comes back, the worker reconnects by itself, the `submit --wait` that was
#      waiting carries on and exits 0 with every image, all identical to render.
#   4. CURVE, two submitters, three jobs at two priorities, two workers: the still of
#      priority 5 submitted last is done before both animations; a submitter cannot
#      cancel or pause the other's job (one line, nothing changes), its owner can; a
#      worker key cannot submit; every image byte-identical to render.
#   5. 1,000 one-image jobs (200 under a sanitizer), ten submitted at a time with
#      --wait: all done, none lost or duplicated; the service's RSS before and after.
#   6. Bounds: unfinished jobs per submitter, files per job, the store's disk use:
#      past each, one line and a non-zero exit, and the jobs accepted before go on; a
#      second service on the same --data is refused in one line; a job whose scenes
#      would write one image twice, or under a name Tessera keeps, is refused at
#      submission with the file and line.
#   7. kill -9 in the middle of an upload (the client stopped half-way through a
#      30 MB PLY file): after the restart there is no job and no partial file; the
#      client, resumed, completes the submission and the job renders identically.
#      kill -9 while an image is being written (its temporary on disk): after the
#      restart the job ends with every image identical and no temporary left.
#   8. Two equal jobs at one priority share one worker: over 1,000 tiles while both
#      run, each gets half within 10% (the tiles in flight, up to a few leases of
#      16, are what a smaller window would measure).
#
# Run from the repository root after make; TESSERA_BIN as for the other scripts,
# TESSERA_SERVE_CASES (e.g. "1 3") to run only those cases, TESSERA_TEST_KEEP=1 to
# keep the logs. Prints one ok/FAIL line per case and a summary; exits 1 if any failed.
# shellcheck disable=SC2317  # functions reached through run_case "$fn"
set -u

BINDIR=${TESSERA_BINDIR:-bin}
BIN=${TESSERA_BIN:-$BINDIR/tessera}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_serve: no tessera binary at '${TESSERA_BIN:-$BINDIR/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
SCALE=1
SANITIZED=0
if grep -qa '__asan_init' "$BIN" 2>/dev/null; then
    SCALE=5
    SANITIZED=1
fi
T_JOB=$((120 * SCALE))
T_STOP=$((5 * SCALE))

PROCS_NAME=e2e_serve
PROCS_CASES=${TESSERA_SERVE_CASES:-}
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"

start_worker() {
    local name=$1
    shift
    start_proc "$name" "$BIN" worker --connect "$EP" --name "$name" "$@"
}

# serve NAME DATA ARGS...: a service on $EP; waits until it listens. SERVE its pid.
serve() {
    local name=$1 data=$2
    shift 2
    start_proc "$name" "$BIN" serve --bind "$EP" --data "$data" "$@"
    SERVE=$SPID
    wait_listen "$((10 * SCALE))" || WHY+="the service did not listen on $PORT; "
}

# stop_serve: SIGTERM; the service must exit 0.
stop_serve() {
    kill -TERM "$SERVE" 2>/dev/null
    if ! wait_pid "$SERVE" "$T_STOP"; then
        WHY+="the service did not stop within ${T_STOP} s of SIGTERM; "
        kill_hard "$SERVE"
    elif [ "$RC" -ne 0 ]; then
        WHY+="the service exited $RC on SIGTERM (stderr: $(oneline "$CD/${PNAME[$SERVE]:-serve}.err")); "
    fi
}

# client NAME ARGS...: tessera ARGS --to $EP in the foreground, for at most T_JOB
# seconds (a --wait waits for a service that is gone); RC its status.
client() {
    local name=$1 cmd=$2
    shift 2
    timeout -k 5 "$T_JOB" "$BIN" "$cmd" --to "$EP" "$@" >"$CD/$name.out" 2>"$CD/$name.err" </dev/null
    RC=$?
    [ "$RC" != 124 ] || WHY+="tessera $cmd did not end within $T_JOB s; "
}

want_rc() {
    [ "$RC" = "$2" ] || WHY+="$1: exit $RC, expected $2 (stderr: $(oneline "$CD/$1.err")); "
}

# jobfield ID FIELD: a field of `tessera job ID --json`.
KEYS=()
jobfield() {
    timeout -k 5 "$T_STOP" "$BIN" job "$1" --to "$EP" "${KEYS[@]}" --json 2>/dev/null |
        python3 -c 'import json,sys; print(json.load(sys.stdin)[sys.argv[1]])' "$2" 2>/dev/null
}

# wait_job ID STATE SECONDS: until job ID is in STATE.
wait_job() {
    local deadline=$(($(now_ms) + $3 * 1000)) s
    while :; do
        s=$(jobfield "$1" state)
        [ "$s" = "$2" ] && return 0
        if [ "$(now_ms)" -ge "$deadline" ]; then
            WHY+="job $1 is '$s' after $3 s, expected $2; "
            return 1
        fi
        sleep 0.1
    done
}

# wait_images ID N SECONDS: until job ID has at least N images done.
wait_images() {
    local deadline=$(($(now_ms) + $3 * 1000)) n
    while :; do
        n=$(jobfield "$1" images_done)
        [ "${n:-0}" -ge "$2" ] 2>/dev/null && return 0
        if [ "$(now_ms)" -ge "$deadline" ]; then
            WHY+="job $1 has ${n:-?} images after $3 s, expected $2; "
            return 1
        fi
        sleep 0.05
    done
}

# reference NAME SCENE...: tessera render of the scenes into $CD/ref_NAME.
reference() {
    local name=$1
    shift
    "$BIN" render -q -j 2 -o "$CD/ref_$name" "$@" >"$CD/ref_$name.out" 2>"$CD/ref_$name.err" ||
        WHY+="render of the reference $name failed; "
}

# same_pngs A B: every PNG of B is in A with the same bytes, and as many. NSAME.
same_pngs() {
    local f n=0 m
    m=$(find "$2" -name '*.png' | wc -l)
    for f in "$2"/*.png; do
        [ -f "$f" ] || continue
        if cmp -s "$f" "$1/$(basename "$f")"; then n=$((n + 1)); else WHY+="$1/$(basename "$f") differs from $f; "; fi
    done
    [ "$(find "$1" -name '*.png' | wc -l)" = "$m" ] || WHY+="$1 has $(find "$1" -name '*.png' | wc -l) PNGs, $2 has $m; "
    NSAME=$n
}

# ---- 1. submit --wait ---------------------------------------------------------------
case_submit() {
    reference a scenes/quick.xml scenes/cornell_knot.xml
    serve serve "$CD/data"
    start_worker w1 -j 1 --cache "$CD/c1"
    start_worker w2 -j 1 --cache "$CD/c2"
    client s1 submit --wait -o "$CD/out1" scenes/quick.xml scenes/cornell_knot.xml
    want_rc s1 0
    local id
    id=$(tail -n 1 "$CD/s1.out")
    [[ "$id" =~ ^[0-9]+$ ]] || WHY+="submit's last line of stdout is '$id', not a job id; "
    same_pngs "$CD/out1" "$CD/ref_a"
    local got=$NSAME
    client s2 submit --wait -o "$CD/out2" scenes/quick.xml scenes/cornell_knot.xml
    want_rc s2 0
    grep -q ' 0 blobs sent' "$CD/s2.err" || WHY+="the second submit sent blobs: $(oneline "$CD/s2.err"); "
    same_pngs "$CD/out2" "$CD/ref_a"
    client j jobs --json
    want_rc j 0
    python3 - "$CD/j.out" <<'PY' || WHY+="jobs --json: $(oneline "$CD/j.out"); "
import json, sys
js = json.load(open(sys.argv[1]))
assert len(js) == 2 and all(j["state"] == "done" and j["images_done"] == j["images_total"] == 2 for j in js), js
PY
    stop_case_workers
    stop_serve
    INFO="$got + $NSAME images identical to render; resubmission: $(grep -o '[0-9]* blobs sent[^,]*' "$CD/s2.err" | head -1)"
}

# The workers of a case (names w*) stop; the service stays.
stop_case_workers() {
    local p
    for p in "${PIDS[@]}"; do
        case "${PNAME[$p]:-}" in w*) stop_worker "$p" ;; esac
    done
}

# ---- 2. priorities, pause, resume, cancel ---------------------------------------
case_priority() {
    reference anim scenes/orbit.xml
    reference still scenes/quick.xml
    serve serve "$CD/data"
    start_worker w1 -j 1 --cache "$CD/c1"
    client sa submit --priority 0 --name anim scenes/orbit.xml
    want_rc sa 0
    local anim still third
    anim=$(tail -n 1 "$CD/sa.out")
    wait_images "$anim" 1 "$T_JOB"
    client ss submit --priority 5 --name still --wait -o "$CD/still" scenes/quick.xml
    want_rc ss 0
    still=$(tail -n 1 "$CD/ss.out")
    local left
    left=$(jobfield "$anim" images_done)
    [ "${left:-48}" -lt 48 ] || WHY+="the animation was done ($left of 48) before the still of priority 5; "
    same_pngs "$CD/still" "$CD/ref_still"
    # pause: nothing new goes out; what was out finishes
    client p pause "$anim"
    want_rc p 0
    [ "$(jobfield "$anim" state)" = paused ] || WHY+="job $anim is not paused; "
    sleep 1
    local n1 n2
    n1=$(jobfield "$anim" tiles_done)
    sleep 1
    n2=$(jobfield "$anim" tiles_done)
    [ "$n1" = "$n2" ] || WHY+="a paused job went on: $n1 then $n2 tiles; "
    # a third job, cancelled while queued behind
    client st submit --priority 0 --name third scenes/orbit.xml
    third=$(tail -n 1 "$CD/st.out")
    client c cancel "$third"
    want_rc c 0
    [ "$(jobfield "$third" state)" = cancelled ] || WHY+="job $third is not cancelled; "
    client c2 cancel "$third"
    [ "$RC" != 0 ] || WHY+="cancelling a cancelled job succeeded; "
    client r resume "$anim"
    want_rc r 0
    wait_job "$anim" done "$T_JOB"
    client f fetch "$anim" -o "$CD/anim"
    want_rc f 0
    same_pngs "$CD/anim" "$CD/ref_anim"
    stop_case_workers
    stop_serve
    INFO="the still done with the animation at $left of 48 images; paused at $n1 tiles, still $n2 a second later; $NSAME animation frames identical"
}

# ---- 3. kill -9 and restart ---------------------------------------------------------
case_restart() {
    reference anim scenes/orbit.xml
    serve serve1 "$CD/data"
    start_worker w1 -j 1 --cache "$CD/c1"
    # a client waits on the job through the restart
    start_proc waiter "$BIN" submit --to "$EP" --wait --name anim -o "$CD/anim" scenes/orbit.xml
    local waiter=$SPID id="" at k
    for ((k = 0; k < 100 * T_JOB; k++)); do
        id=$(tail -n 1 "$CD/waiter.out" 2>/dev/null)
        [ -n "$id" ] && break
        sleep 0.01
    done
    wait_images "$id" 8 "$T_JOB"
    at=$(jobfield "$id" images_done)
    kill_hard "$SERVE"
    serve serve2 "$CD/data"
    wait_job "$id" done "$T_JOB"
    wait_pid "$waiter" "$T_JOB"
    [ "$RC" = 0 ] || WHY+="submit --wait across the restart exited $RC: $(oneline "$CD/waiter.err"); "
    same_pngs "$CD/anim" "$CD/ref_anim"
    local waited=$NSAME
    client f fetch "$id" -o "$CD/fetched"
    want_rc f 0
    same_pngs "$CD/fetched" "$CD/ref_anim"
    stop_case_workers
    stop_serve
    INFO="killed at $at of 48 images; after the restart submit --wait got $waited of 48 identical, fetch $NSAME"
}

# ---- 4. CURVE: two submitters, three jobs at two priorities, two workers ---------------
case_keys() {
    local k=$CD/keys n
    mkdir -p "$k"
    for n in svc w1 w2 alice bob; do "$BIN" keygen "$k/$n" >/dev/null 2>&1 || WHY+="keygen $n failed; "; done
    cat "$k/w1.pub" "$k/w2.pub" >"$k/workers.allow"
    { echo "$(cat "$k/alice.pub") alice"; echo "$(cat "$k/bob.pub") bob"; } >"$k/submitters"
    reference anim scenes/orbit.xml
    reference still scenes/quick.xml
    serve serve "$CD/data" --key "$k/svc.key" --allow "$k/workers.allow" --submitters "$k/submitters"
    local A=(--key "$k/alice.key" --server-key "$k/svc.pub") B=(--key "$k/bob.key" --server-key "$k/svc.pub")
    start_worker w1 -j 1 --cache "$CD/c1" --key "$k/w1.key" --server-key "$k/svc.pub"
    start_worker w2 -j 1 --cache "$CD/c2" --key "$k/w2.key" --server-key "$k/svc.pub"
    client sa submit "${A[@]}" --name a scenes/orbit.xml
    want_rc sa 0
    client sb submit "${B[@]}" --name b scenes/orbit.xml
    want_rc sb 0
    local a b
    a=$(tail -n 1 "$CD/sa.out")
    b=$(tail -n 1 "$CD/sb.out")
    KEYS=("${A[@]}")
    wait_images "$a" 1 "$T_JOB"
    # the still of priority 5, submitted last, is done before either animation
    client sc submit "${B[@]}" --name still --priority 5 --wait -o "$CD/still" scenes/quick.xml
    want_rc sc 0
    local ia ib
    ia=$(jobfield "$a" images_done)
    ib=$(jobfield "$b" images_done)
    [ "${ia:-48}" -lt 48 ] && [ "${ib:-48}" -lt 48 ] ||
        WHY+="an animation was done ($ia, $ib of 48) before the still of priority 5; "
    same_pngs "$CD/still" "$CD/ref_still"
    # ownership: bob cannot touch alice's job; a refusal is one line and changes nothing
    client cb cancel "$a" "${B[@]}"
    [ "$RC" = 1 ] || WHY+="bob cancelled alice's job (exit $RC); "
    grep -q 'belongs to alice' "$CD/cb.err" || WHY+="bob's refusal: $(oneline "$CD/cb.err"); "
    [ "$(wc -l <"$CD/cb.err")" = 1 ] || WHY+="bob's refusal is not one line; "
    client pb pause "$a" "${B[@]}"
    [ "$RC" = 1 ] || WHY+="bob paused alice's job (exit $RC); "
    [ "$(jobfield "$a" state)" = running ] || WHY+="alice's job is '$(jobfield "$a" state)' after bob's refusals; "
    client pa pause "$a" "${A[@]}"
    want_rc pa 0
    [ "$(jobfield "$a" state)" = paused ] || WHY+="alice's pause left her job '$(jobfield "$a" state)'; "
    client ra resume "$a" "${A[@]}"
    want_rc ra 0
    # a worker key may not submit; bob cancels a job of his own
    client sw submit --key "$k/w1.key" --server-key "$k/svc.pub" scenes/quick.xml
    [ "$RC" = 1 ] || WHY+="a worker key submitted a job (exit $RC); "
    grep -q 'may not submit' "$CD/sw.err" || WHY+="the worker key's refusal: $(oneline "$CD/sw.err"); "
    client sd submit "${B[@]}" --name d scenes/orbit.xml
    local dd
    dd=$(tail -n 1 "$CD/sd.out")
    client cd cancel "$dd" "${B[@]}"
    want_rc cd 0
    [ "$(jobfield "$dd" state)" = cancelled ] || WHY+="bob's cancel left his job '$(jobfield "$dd" state)'; "
    wait_job "$a" done "$T_JOB"
    wait_job "$b" done "$T_JOB"
    client fa fetch "$a" -o "$CD/a" "${A[@]}"
    same_pngs "$CD/a" "$CD/ref_anim"
    local na=$NSAME
    client fb fetch "$b" -o "$CD/b" "${B[@]}"
    same_pngs "$CD/b" "$CD/ref_anim"
    KEYS=()
    stop_case_workers
    stop_serve
    INFO="the still done with the animations at $ia and $ib of 48; bob refused: $(oneline "$CD/cb.err" 80); worker key: $(oneline "$CD/sw.err" 80); $na + $NSAME frames identical"
}

# ---- 5. a thousand jobs ---------------------------------------------------------------
rss_kb() { awk '/^VmRSS/ { print $2 }' "/proc/$1/status" 2>/dev/null; }

case_many() {
    local n=1000
    [ "$SANITIZED" = 1 ] && n=200
    reference one tests/data/ok_scene.xml
    serve serve "$CD/data" --max-queued 100000
    start_worker w1 -j 1 --cache "$CD/c1"
    start_worker w2 -j 1 --cache "$CD/c2"
    local r0 r1 i k t0 bad=0 img
    img=$(ls "$CD/ref_one" | head -1)
    client warm submit --wait -o "$CD/warm" tests/data/ok_scene.xml
    r0=$(rss_kb "$SERVE")
    t0=$(now_ms)
    local batch
    for ((i = 0; i < n; i += 10)); do
        batch=()
        for ((k = i; k < i + 10; k++)); do
            timeout -k 5 "$T_JOB" "$BIN" submit --to "$EP" --wait -o "$CD/m/$k" tests/data/ok_scene.xml \
                >"$CD/m_$k.out" 2>"$CD/m_$k.err" </dev/null &
            batch+=($!)
        done
        wait "${batch[@]}"
        for ((k = i; k < i + 10; k++)); do
            cmp -s "$CD/m/$k/$img" "$CD/ref_one/$img" || bad=$((bad + 1))
        done
    done
    local secs
    secs=$(since "$t0")
    r1=$(rss_kb "$SERVE")
    [ "$bad" = 0 ] || WHY+="$bad of $n jobs did not give the reference image; "
    client j jobs --json
    python3 - "$CD/j.out" "$((n + 1))" <<'PY' || WHY+="jobs --json after the run: $(oneline "$CD/j.out"); "
import json, sys
js = json.load(open(sys.argv[1]))
ids = [j["id"] for j in js]
assert len(js) == int(sys.argv[2]) and len(set(ids)) == len(ids), (len(js), len(set(ids)))
assert all(j["state"] == "done" for j in js)
PY
    [ "$((r1 - r0))" -lt 262144 ] || WHY+="the service grew from $r0 to $r1 kB over $n jobs; "
    stop_case_workers
    stop_serve
    INFO="$n jobs in $secs s; service RSS $r0 kB before, $r1 kB after"
}

# ---- 6. bounds -------------------------------------------------------------------------
case_bounds() {
    serve serve "$CD/data" --max-queued 1 --max-files 3 --max-disk 1000000
    # a second service on the same data folder would run its jobs twice: refused
    timeout -k 5 "$T_STOP" "$BIN" serve --bind "tcp://127.0.0.1:$((PORT + 1))" --data "$CD/data" \
        >"$CD/second.out" 2>"$CD/second.err" </dev/null
    RC=$?
    [ "$RC" = 2 ] || WHY+="a second service on the data folder: exit $RC; "
    grep -q 'another service runs on this data folder' "$CD/second.err" ||
        WHY+="a second service: $(oneline "$CD/second.err"); "
    client s1 submit --name first scenes/quick.xml
    want_rc s1 0
    local first
    first=$(tail -n 1 "$CD/s1.out")
    client s2 submit --name second scenes/orbit.xml
    [ "$RC" != 0 ] || WHY+="a second unfinished job of one submitter was taken past --max-queued 1; "
    grep -q 'unfinished jobs: at most 1' "$CD/s2.err" || WHY+="--max-queued: $(oneline "$CD/s2.err"); "
    [ "$(wc -l <"$CD/s2.err")" -le 2 ] || WHY+="--max-queued refusal: $(wc -l <"$CD/s2.err") lines; "
    client s3 submit --name files scenes/terrain_flyover.xml
    grep -q 'at most 3 files a job' "$CD/s3.err" || WHY+="--max-files: $(oneline "$CD/s3.err"); "
    start_worker w1 -j 2 --cache "$CD/c1"
    wait_job "$first" done "$T_JOB"
    # scenes the job could not write: refused at submission, naming the file and line
    mkdir -p "$CD/dup"
    cp scenes/quick.xml "$CD/dup/a.xml"
    cp scenes/quick.xml "$CD/dup/b.xml"
    client sdup submit "$CD/dup/a.xml" "$CD/dup/b.xml"
    [ "$RC" = 2 ] || WHY+="two scenes writing one image: exit $RC; "
    grep -q "b.xml:21: ImageName 'quick.png' of Camera 1 is also written by an earlier scene" "$CD/sdup.err" ||
        WHY+="two scenes writing one image: $(oneline "$CD/sdup.err"); "
    client sres submit tests/data/imagename_journal.xml
    [ "$RC" = 2 ] || WHY+="an image named .tessera-journal: exit $RC; "
    grep -q "imagename_journal.xml:14: ImageName '.tessera-journal'" "$CD/sres.err" ||
        WHY+="an image named .tessera-journal: $(oneline "$CD/sres.err"); "
    client s4 submit --name big scenes/cornell_knot.xml
    [ "$RC" != 0 ] || WHY+="a job past --max-disk was taken; "
    grep -q 'max-disk' "$CD/s4.err" || WHY+="--max-disk: $(oneline "$CD/s4.err"); "
    client j jobs --json
    python3 - "$CD/j.out" <<'PY' || WHY+="jobs after the refusals: $(oneline "$CD/j.out"); "
import json, sys
js = json.load(open(sys.argv[1]))
assert [j["name"] for j in js] == ["first"] and js[0]["state"] == "done", js
PY
    stop_case_workers
    stop_serve
    INFO="$(oneline "$CD/s2.err" 90) $(oneline "$CD/s4.err" 90)"
}

# ---- 7. kill -9 mid-upload, and while an image is being written -----------------
# A scene of tests/data/ok_scene.xml whose PLY file is padded to 30 MB with unused vertices.
big_scene() {
    mkdir -p "$1"
    sed 's|ok_tetra.ply|big.ply|' tests/data/ok_scene.xml >"$1/scene.xml"
    python3 - "$1/big.ply" <<'PY'
import struct, sys
n = 2_500_000
with open(sys.argv[1], "wb") as f:
    f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n"
            b"property float y\nproperty float z\nelement face 4\n"
            b"property list uchar int vertex_indices\nend_header\n" % (4 + n))
    f.write(struct.pack("<12f", 0, 0, -3, 1, 0, -4, -1, 0, -4, 0, 1, -3.5))
    f.write(bytes(12 * n))
    for t in ((0, 1, 2), (0, 3, 1), (1, 3, 2), (2, 3, 0)):
        f.write(struct.pack("<B3i", 3, *t))
PY
}

case_cut() {
    big_scene "$CD/big"
    reference big "$CD/big/scene.xml"
    serve serve1 "$CD/data"
    start_proc sub "$BIN" submit --to "$EP" --timeout-ms 60000 --name cut "$CD/big/scene.xml"
    local sub=$SPID i part=""
    kill -STOP "$sub"
    for ((i = 0; i < 4000; i++)); do
        part=$(find "$CD/data/blobs/incoming" -type f -size +0 2>/dev/null | head -1)
        [ -n "$part" ] && break
        kill -CONT "$sub"
        sleep 0.002
        kill -STOP "$sub"
    done
    [ -n "$part" ] || WHY+="never caught the upload half-way; "
    local cut_at
    cut_at=$(stat -c %s "$part" 2>/dev/null)
    kill_hard "$SERVE"
    serve serve2 "$CD/data"
    client j0 jobs --json
    [ "$(tr -d ' \n' <"$CD/j0.out")" = "[]" ] || WHY+="a job after a submission cut off: $(oneline "$CD/j0.out"); "
    [ -z "$(find "$CD/data/blobs/incoming" -type f)" ] || WHY+="a partial upload is left after the restart; "
    kill -CONT "$sub"
    wait_pid "$sub" "$T_JOB"
    [ "$RC" = 0 ] || WHY+="the resumed submission exited $RC: $(oneline "$CD/sub.err"); "
    local id
    id=$(tail -n 1 "$CD/sub.out")
    start_worker w1 -j 2 --cache "$CD/c1"
    wait_job "$id" done "$T_JOB"
    client f fetch "$id" -o "$CD/cutout"
    same_pngs "$CD/cutout" "$CD/ref_big"
    local n1=$NSAME
    # kill -9 while an image is being written
    sed 's|<ImageResolution>64 48</ImageResolution>|<ImageResolution>2400 1800</ImageResolution>|' \
        tests/data/ok_scene.xml >"$CD/big/large.xml"
    cp tests/data/ok_tetra.ply "$CD/big/"
    reference large "$CD/big/large.xml"
    client s2 submit --name large "$CD/big/large.xml"
    local id2 tmp=""
    id2=$(tail -n 1 "$CD/s2.out")
    for ((i = 0; i < 20000; i++)); do
        tmp=$(find "$CD/data/jobs/$id2/images" -name '.*.png.tmp.*' 2>/dev/null | head -1)
        [ -n "$tmp" ] && break
        sleep 0.005
    done
    [ -n "$tmp" ] || WHY+="never saw an image being written; "
    kill_hard "$SERVE"
    serve serve3 "$CD/data"
    wait_job "$id2" done "$T_JOB"
    client f2 fetch "$id2" -o "$CD/largeout"
    same_pngs "$CD/largeout" "$CD/ref_large"
    [ -z "$(find "$CD/data/jobs/$id2/images" -name '.*.tmp.*')" ] || WHY+="a temporary is left in job $id2's images; "
    stop_case_workers
    stop_serve
    INFO="upload cut at $cut_at bytes: no job, then $n1 images identical; killed while writing $(basename "$tmp"): $NSAME identical"
}

# ---- 8. fair share ---------------------------------------------------------------------
case_share() {
    serve serve "$CD/data"
    client a submit --name a scenes/orbit.xml
    client b submit --name b scenes/orbit.xml
    local a b
    a=$(tail -n 1 "$CD/a.out")
    b=$(tail -n 1 "$CD/b.out")
    start_worker w1 -j 1 --cache "$CD/c1"
    wait_images "$a" 1 "$T_JOB"
    local a0 b0 a1 b1 da db
    a0=$(jobfield "$a" tiles_done)
    b0=$(jobfield "$b" tiles_done)
    local deadline=$(($(now_ms) + T_JOB * 1000))
    while :; do
        a1=$(jobfield "$a" tiles_done)
        b1=$(jobfield "$b" tiles_done)
        [ $((a1 - a0 + b1 - b0)) -ge 1000 ] && break
        [ "$(now_ms)" -lt "$deadline" ] || break
        sleep 0.1
    done
    da=$((a1 - a0))
    db=$((b1 - b0))
    python3 -c "import sys; a, b = $da, $db; sys.exit(0 if a + b >= 1000 and abs(a - b) <= 0.1 * (a + b) / 2 else 1)" ||
        WHY+="shares over $((da + db)) tiles: $da and $db; "
    stop_case_workers
    stop_serve
    INFO="over $((da + db)) tiles: $da and $db"
}

echo "== tessera serve ($BIN$([ "$SANITIZED" = 1 ] && echo ", sanitizer build: time bounds x$SCALE"))"
T_BEGIN=$(now_ms)
run_case "1. submit --wait: images identical to render; a resubmission sends no blob" case_submit
run_case "2. priorities, pause, resume and cancel with one worker" case_priority
run_case "3. kill -9 the service mid-job, start it again: the job ends, identical" case_restart
run_case "4. CURVE: two submitters, three jobs, two priorities, two workers; ownership" case_keys
run_case "5. 1,000 one-image jobs, ten at a time: all done, none lost or duplicated" case_many
run_case "6. bounds: jobs per submitter, files per job, disk: one line each, nothing accepted lost" case_bounds
run_case "7. kill -9 mid-upload and mid-write: no half job; the jobs end identical" case_cut
run_case "8. two equal jobs share one worker within 10%" case_share
procs_summary

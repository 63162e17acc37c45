#!/usr/bin/env bash
# bench/serve.sh: what the service costs, on this machine.
#
#   bench/serve.sh [RUNS] [JOBS]      (defaults 21 and 1000)
#
#   first tile  a small scene (tests/data/ok_scene.xml, blobs already stored)
#               submitted RUNS times to `tessera serve -v` with two idle
#               `tessera worker -j 1`: from the start of `tessera submit` (the
#               process) to the service sending the job's first TILE (its log
#               line, Unix time), and from the SUBMIT's acceptance to that TILE;
#               medians
#   resubmit    scenes/orbit.xml (48 frames, two PLY files) submitted twice: the
#               bytes each submission sent
#   many        JOBS one-image jobs, ten submitted at a time with --wait: jobs per
#               second, the service's RSS before and after
#   share       three equal jobs (scenes/orbit.xml) at one priority on one worker:
#               each job's tiles done every 0.5 s, while all three run
set -eu
RUNS=${1:-21}
JOBS=${2:-1000}
root=$(cd "$(dirname "$0")/.." && pwd)
BIN=${TESSERA_BIN:-$root/bin/tessera}
cd "$root"
T=$(mktemp -d /tmp/tessera_bench_serve.XXXXXX)
PORT=$((21000 + RANDOM % 9000))
EP=tcp://127.0.0.1:$PORT
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    wait 2>/dev/null || true
    rm -rf "$T"
}
trap cleanup EXIT
start() {
    "$@" &
    pids+=($!)
}
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
now_us() { echo $(($(date +%s%N) / 1000)); }

echo "# bench/serve.sh $RUNS $JOBS: $(date -u +%Y-%m-%d), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
start "$BIN" serve -v --bind "$EP" --data "$T/data" --max-queued 100000 2>"$T/serve.err"
SERVE=${pids[-1]}
sleep 0.3
start "$BIN" worker --connect "$EP" -j 1 --cache "$T/c1" 2>/dev/null
start "$BIN" worker --connect "$EP" -j 1 --cache "$T/c2" 2>/dev/null
"$BIN" submit --to "$EP" --wait -o "$T/warm" tests/data/ok_scene.xml >/dev/null 2>&1

# ---- first tile --------------------------------------------------------------------------
: >"$T/first"
for ((i = 0; i < RUNS; i++)); do
    t0=$(now_us)
    id=$("$BIN" submit --to "$EP" tests/data/ok_scene.xml 2>/dev/null | tail -n 1)
    for ((k = 0; k < 400; k++)); do
        line=$(grep "job $id: first tile out" "$T/serve.err" || true)
        [ -n "$line" ] && break
        sleep 0.01
    done
    at=$(sed -n 's/.*(at \([0-9]*\) us).*/\1/p' <<<"$line")
    in=$(sed -n 's/.*first tile out \([0-9.]*\) ms.*/\1/p' <<<"$line")
    echo "$(((at - t0) / 10))e-2 $in" >>"$T/first"
    "$BIN" fetch "$id" --to "$EP" -o "$T/f$i" >/dev/null 2>&1 || true
done
printf 'first tile out, small scene (median of %d): %.2f ms from the start of tessera submit, %.2f ms from the SUBMIT accepted\n' \
    "$RUNS" "$(awk '{ print $1 }' "$T/first" | median)" "$(awk '{ print $2 }' "$T/first" | median)"

# ---- resubmit ----------------------------------------------------------------------------
for k in 1 2; do
    "$BIN" submit --to "$EP" --name "orbit$k" scenes/orbit.xml 2>"$T/re$k.err" >/dev/null
    echo "orbit.xml submission $k: $(grep -o '[0-9]* blobs sent ([0-9]* bytes)' "$T/re$k.err")"
done
# the two orbit jobs finish before the next part
for id in $("$BIN" jobs --to "$EP" --json | python3 -c 'import json,sys; print(" ".join(str(j["id"]) for j in json.load(sys.stdin) if j["state"] != "done"))'); do
    "$BIN" submit --help >/dev/null
    until [ "$("$BIN" job "$id" --to "$EP" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')" = done ]; do sleep 0.2; done
done

# ---- many --------------------------------------------------------------------------------
r0=$(awk '/^VmRSS/ { print $2 }' "/proc/$SERVE/status")
t0=$(now_us)
for ((i = 0; i < JOBS; i += 10)); do
    batch=()
    for ((k = i; k < i + 10 && k < JOBS; k++)); do
        "$BIN" submit --to "$EP" --wait -o "$T/m/$k" tests/data/ok_scene.xml >/dev/null 2>&1 &
        batch+=($!)
    done
    wait "${batch[@]}"
done
t1=$(now_us)
r1=$(awk '/^VmRSS/ { print $2 }' "/proc/$SERVE/status")
printf '%d one-image jobs, ten at a time: %.1f s, %.1f jobs/s; service RSS %d kB before, %d kB after\n' \
    "$JOBS" "$(((t1 - t0) / 1000))e-3" "$(python3 -c "print($JOBS / (($t1 - $t0) / 1e6))")" "$r0" "$r1"

# ---- share -------------------------------------------------------------------------------
kill "${pids[1]}" 2>/dev/null || true # one worker left
ids=()
for n in a b c; do
    ids+=("$("$BIN" submit --to "$EP" --name "share_$n" scenes/orbit.xml 2>/dev/null | tail -n 1)")
done
echo "three equal jobs (orbit.xml, 960 tiles each) on one worker -j 1: tiles done"
echo "| s | ${ids[0]} | ${ids[1]} | ${ids[2]} |"
echo "|---|---|---|---|"
t0=$(now_us)
while :; do
    row=$("$BIN" jobs --to "$EP" --json | python3 -c '
import json, sys
want = sys.argv[1:]
js = {str(j["id"]): j for j in json.load(sys.stdin)}
print(" ".join(str(js[i]["tiles_done"]) + ("" if js[i]["state"] != "done" else "*") for i in want))' "${ids[@]}")
    t=$(($(now_us) - t0))
    # shellcheck disable=SC2086
    set -- $row
    printf '| %.1f | %s | %s | %s |\n' "$((t / 1000))e-3" "$1" "$2" "$3"
    case "$row" in *"*"*) break ;; esac
    sleep 0.5
done

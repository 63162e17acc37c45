#!/usr/bin/env bash
# tests/e2e_cli.sh: the `tessera` command line, end to end, with real files.
#
#   - usage errors exit 2 with exactly one line on stderr and create nothing;
#   - --help exits 0 and documents every option;
#   - -o creates nested folders; an -o that cannot be a folder exits 1 in one line;
#   - --stats writes valid JSON with per-scene parse/build/render ms, triangles, rays,
#     and the job's render_ms;
#   - the same scene gives byte-identical PNGs for --tile 1/7/32/4096 and -j 1/2;
#   - an image carries its final name only when complete, and no ".*.tmp.*" is
#     ever left behind, not even when the final rename fails;
#   - without a terminal, a successful render writes nothing to stderr.
# Uses tests/data/ok_scene.xml (64x48, two cameras: ok_front.png, ok_side.png).
#
# Run from the repository root: TESSERA_BIN=build/asan/bin/tessera tests/e2e_cli.sh
# Prints one line per check and a summary; exits 1 if any check failed.
set -u

BIN=${TESSERA_BIN:-bin/tessera}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_cli: no tessera binary at '${TESSERA_BIN:-bin/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
SCENE=tests/data/ok_scene.xml
BAD=tests/data/bad_material_ref.xml
if [ ! -f "$SCENE" ]; then
    echo "e2e_cli: run me from the repository root ($SCENE not found)"
    exit 1
fi
IMAGES="ok_front.png ok_side.png"
TIME_LIMIT=30

TMP=$(mktemp -d "${TMPDIR:-/tmp}/tessera_cli.XXXXXX") || exit 1
trap 'rm -rf "$TMP"' EXIT
trap 'exit 130' INT TERM

npass=0
nfail=0
failed=()

report() {
    if [ -z "$WHY" ]; then
        npass=$((npass + 1))
        printf 'ok   %s\n' "$1"
    else
        nfail=$((nfail + 1))
        failed+=("$1")
        printf 'FAIL %s: %s\n' "$1" "${WHY%; }"
        if [ -s "$TMP/stderr" ]; then
            printf '       stderr: %s\n' "$(head -c 300 "$TMP/stderr" | tr '\n' '|')"
        fi
    fi
}

# tess ARGS...: runs the binary (no subcommand added) with a timeout and no
# core dumps; sets RC; leaves $TMP/stdout, $TMP/stderr.
tess() {
    (
        ulimit -c 0
        timeout -k 2 "$TIME_LIMIT" "$BIN" "$@"
        exit $?
    ) >"$TMP/stdout" 2>"$TMP/stderr" </dev/null
    RC=$?
}

stderr_lines() {
    awk 'END { print NR }' "$TMP/stderr"
}

# Appends to WHY: timeouts, signals, a wrong status, sanitizer reports.
check_status() {
    local want=$1
    if [ "$RC" -eq 124 ] || [ "$RC" -eq 137 ]; then
        WHY+="timed out after ${TIME_LIMIT} s; "
    elif [ "$RC" -gt 128 ]; then
        WHY+="killed by signal $((RC - 128)) (crash); "
    elif [ "$RC" -ne "$want" ]; then
        WHY+="exit status $RC, expected $want; "
    fi
    if grep -Eq 'AddressSanitizer|LeakSanitizer|ThreadSanitizer|runtime error:' "$TMP/stderr"; then
        WHY+="sanitizer report; "
    fi
}

# One line on stderr, containing MSG.
check_one_line() {
    local msg=$1 n
    n=$(stderr_lines)
    [ "$n" -eq 1 ] || WHY+="$n lines on stderr, expected 1; "
    grep -Fq -- "$msg" "$TMP/stderr" || WHY+="stderr lacks '$msg'; "
}

# No hidden temporaries (".NAME.tmp.PID.N") anywhere under DIR.
check_no_tmp() {
    local left
    left=$(find "$1" -name '.*.tmp.*' 2>/dev/null | head -3 | tr '\n' ' ')
    [ -z "$left" ] || WHY+="temporary files left: $left; "
}

# Exactly the files NAMES... in DIR, each a complete PNG.
check_pngs() {
    local dir=$1 f
    shift
    for f in "$@"; do
        is_complete_png "$dir/$f" || WHY+="$f missing or not a complete PNG; "
    done
    local extra
    # shellcheck disable=SC2010  # names here are ours, plain ASCII
    extra=$(ls -A "$dir" 2>/dev/null | grep -vxF "$(printf '%s\n' "$@")" | head -3 | tr '\n' ' ')
    [ -z "$extra" ] || WHY+="unexpected files in $dir: $extra; "
}

# PNG signature at the start and an IEND chunk at the very end.
is_complete_png() {
    [ -f "$1" ] || return 1
    [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ] || return 1
    [ "$(tail -c 12 "$1" | od -An -tx1 | tr -d ' \n')" = "0000000049454e44ae426082" ]
}

echo "== usage errors: exit 2, one line, nothing created ($BIN)"
# usage NAME EXPECTED_SUBSTRING ARGS...: ARGS follow the binary name; runs in an
# empty working folder, which must stay empty (a usage error creates nothing).
usage() {
    local name=$1 msg=$2
    shift 2
    WHY=""
    rm -rf "$TMP/u"
    mkdir -p "$TMP/u"
    local here=$PWD
    (
        cd "$TMP/u" || exit 99
        ulimit -c 0
        timeout -k 2 "$TIME_LIMIT" "$BIN" "$@"
        exit $?
    ) >"$TMP/stdout" 2>"$TMP/stderr" </dev/null
    RC=$?
    cd "$here" || exit 1
    check_status 2
    check_one_line "$msg"
    [ -s "$TMP/stdout" ] && WHY+="wrote to stdout; "
    local made
    made=$(ls -A "$TMP/u" | head -3 | tr '\n' ' ')
    [ -z "$made" ] || WHY+="created '$made' in the working folder; "
    report "$name"
}
S="$PWD/$SCENE"
usage "render without a scene" "no scene" render
usage "render -o DIR without a scene" "no scene" render -o out
usage "unknown long option" "--bogus" render --bogus -o out "$S"
usage "unknown short option" "-x" render -x -o out "$S"
usage "-j 0" "-j" render -j 0 -o out "$S"
usage "-j abc" "-j" render -j abc -o out "$S"
usage "-j -3" "-j" render -j -3 -o out "$S"
usage "-j 4x" "-j" render -j 4x -o out "$S"
usage "-j 100000" "-j" render -j 100000 -o out "$S"
usage "--tile 0" "--tile" render --tile 0 -o out "$S"
usage "--tile 99999" "--tile" render --tile 99999 -o out "$S"
usage "--tile 4097" "--tile" render --tile 4097 -o out "$S"
usage "--tile ''" "--tile" render --tile '' -o out "$S"
usage "--round bad" "--round" render --round bad -o out "$S"
usage "--backfaces bad" "--backfaces" render --backfaces bad -o out "$S"
usage "--min-workers 0" "--min-workers" coordinator --min-workers 0 -o out "$S"
usage "--min-workers 4097" "--min-workers" coordinator --min-workers 4097 -o out "$S"
usage "worker --patience 0" "--patience" worker --connect tcp://127.0.0.1:1 --patience 0
usage "worker --patience 86401" "--patience" worker --connect tcp://127.0.0.1:1 --patience 86401
usage "worker --patience 2s" "--patience" worker --connect tcp://127.0.0.1:1 --patience 2s
usage "unknown subcommand" "unknown command 'frobnicate'" frobnicate "$S"
usage "missing value: -o last" "-o" render "$S" -o
usage "-o ''" "-o" render -o '' "$S"
usage "missing value: -j last" "-j" render "$S" -j
usage "missing value: --tile last" "--tile" render "$S" --tile
usage "missing value: --stats last" "--stats" render "$S" --stats
usage "missing value: --round last" "--round" render "$S" --round
usage "missing value: --backfaces last" "--backfaces" render "$S" --backfaces

WHY=""
tess
check_status 2
[ -s "$TMP/stderr" ] || WHY+="no usage text on stderr; "
report "no command at all: exit 2 and usage on stderr"

echo "== help"
help_check() {
    local name=$1
    shift
    WHY=""
    tess "$@"
    check_status 0
    [ -s "$TMP/stderr" ] && WHY+="wrote to stderr; "
    report "$name"
}
help_check "tessera --help" --help
help_check "tessera help" help
help_check "tessera render -h" render -h
WHY=""
tess render --help
check_status 0
[ -s "$TMP/stderr" ] && WHY+="wrote to stderr; "
for opt in -o -j --tile --stats --round --backfaces -q; do
    # the option as a word of its own: "-o," "-o DIR" "  -q"
    grep -Eq -- "(^|[[:space:],\[])${opt}([[:space:],=]|$)" "$TMP/stdout" || WHY+="does not document $opt; "
done
for word in down nearest cull keep; do
    grep -q -- "$word" "$TMP/stdout" || WHY+="does not name the value '$word'; "
done
report "tessera render --help documents -o -j --tile --stats --round --backfaces -q"

echo "== output folder"
WHY=""
tess render -q -o "$TMP/a/b/c/d" "$SCENE"
check_status 0
check_pngs "$TMP/a/b/c/d" $IMAGES
check_no_tmp "$TMP/a"
report "-o creates nested missing folders"

: >"$TMP/regular_file"
WHY=""
tess render -q -o "$TMP/regular_file/sub" "$SCENE"
check_status 1
check_one_line "regular_file/sub"
report "-o under a regular file: exit 1, one line naming the folder"

WHY=""
tess render -q -o "$TMP/regular_file" "$SCENE"
check_status 1
check_one_line "regular_file"
[ -f "$TMP/regular_file" ] && [ ! -s "$TMP/regular_file" ] || WHY+="the regular file was changed; "
report "-o naming a regular file: exit 1, one line"

# A folder the user cannot write in is refused before any rendering. Root writes
# anywhere, so as root the case runs as the user nobody (setpriv), in a folder
# of its own that nobody can enter.
AS=()
if [ "$(id -u)" = 0 ]; then
    if command -v setpriv >/dev/null && id nobody >/dev/null 2>&1; then
        AS=(setpriv --reuid=nobody --regid="$(id -g nobody)" --clear-groups)
    else
        AS=(none)
    fi
fi
if [ "${AS[0]:-}" != none ]; then
    WHY=""
    RO=$(mktemp -d "${TMPDIR:-/tmp}/tessera_cli_ro.XXXXXX") || exit 1
    chmod 755 "$RO"
    mkdir -p "$RO/readonly"
    chmod 555 "$RO/readonly"
    (
        ulimit -c 0
        timeout -k 2 "$TIME_LIMIT" "${AS[@]}" "$BIN" render -q -o "$RO/readonly" "$PWD/$SCENE"
        exit $?
    ) >"$TMP/stdout" 2>"$TMP/stderr" </dev/null
    RC=$?
    check_status 1
    check_one_line "readonly"
    check_no_tmp "$RO/readonly"
    [ -z "$(ls -A "$RO/readonly")" ] || WHY+="files appeared in the read-only folder; "
    chmod 755 "$RO/readonly"
    rm -rf "$RO"
    report "-o read-only folder${AS:+ (as nobody)}: exit 1 before rendering, one line, nothing written"
else
    echo "skip -o read-only folder (root, and no setpriv or no user nobody)"
fi

# The final name is taken by a folder: the rename fails; the other camera's
# image is still written; no temporary is left.
WHY=""
mkdir -p "$TMP/blocked/ok_front.png"
tess render -q -o "$TMP/blocked" "$SCENE"
check_status 1
check_one_line "ok_front.png"
check_no_tmp "$TMP/blocked"
is_complete_png "$TMP/blocked/ok_side.png" || WHY+="ok_side.png missing or not a complete PNG; "
[ -d "$TMP/blocked/ok_front.png" ] || WHY+="the folder in the way was replaced; "
report "final name taken by a folder: exit 1, one line, no temporary left"

echo "== --stats"
# stats_check NAME WANT_RC NSCENES ARGS...
stats_check() {
    local name=$1 want=$2 nscenes=$3
    shift 3
    WHY=""
    rm -rf "$TMP/st"
    tess render -q -o "$TMP/st/out" --stats "$TMP/st/stats.json" "$@"
    check_status "$want"
    check_no_tmp "$TMP/st"
    if ! python3 -m json.tool "$TMP/st/stats.json" >/dev/null 2>&1; then
        WHY+="stats file missing or not valid JSON; "
    elif ! python3 - "$TMP/st/stats.json" "$nscenes" >"$TMP/py" 2>&1 <<'PY'; then
import json, sys
doc = json.load(open(sys.argv[1]))
want = int(sys.argv[2])
scenes = doc["scenes"] if isinstance(doc, dict) else doc
assert isinstance(scenes, list), "no list of scenes"
assert len(scenes) == want, "%d scenes, expected %d" % (len(scenes), want)
num = (int, float)
for s in scenes:
    for k in ("parse_ms", "build_ms", "render_ms", "triangles"):
        assert isinstance(s.get(k), num) and not isinstance(s.get(k), bool), "%s: no number %s" % (s.get("file"), k)
        assert s[k] >= 0, "%s: negative %s" % (s.get("file"), k)
    r = s.get("rays")
    assert isinstance(r, num) or (isinstance(r, dict) and isinstance(r.get("total"), num)), "no rays"
ok = [s for s in scenes if s.get("ok", True)]
assert ok, "no scene rendered"
for s in ok:
    rays = s["rays"]["total"] if isinstance(s["rays"], dict) else s["rays"]
    assert s["triangles"] > 0 and rays >= 64 * 48 * 2, "%s: triangles %s rays %s" % (s.get("file"), s["triangles"], rays)
# the job's window holds every scene's: first tile out to last image written
job = doc["farm"]["render_ms"]
assert isinstance(job, num) and job > 0, "no job render_ms"
assert job >= max(s["render_ms"] for s in ok) - 0.002, "job render_ms %s below a scene's" % job
PY
        WHY+="stats content: $(tail -n1 "$TMP/py"); "
    fi
    report "$name"
}
stats_check "--stats: valid JSON with parse/build/render ms, triangles, rays" 0 1 "$SCENE"
stats_check "--stats with a bad scene too: exit 2, both scenes listed" 2 2 "$SCENE" "$BAD"
WHY=""
tess render -q -o "$TMP/st2" --stats "$TMP/regular_file/stats.json" "$SCENE"
check_status 1
check_one_line "stats.json"
report "--stats into an impossible path: exit 1, one line"

echo "== the same image for every tile size and thread count"
WHY=""
tess render -q -j 1 --tile 32 -o "$TMP/ref" "$SCENE"
check_status 0
check_pngs "$TMP/ref" $IMAGES
report "reference render (-j 1 --tile 32)"
for args in "--tile 1" "--tile 7" "--tile=7 -j 2" "--tile 32" "--tile 4096" "-j 1" "-j 2" "-j 2 --tile 1" \
    "-j 3 --tile 5"; do
    WHY=""
    rm -rf "${TMP:?}/variant"
    # shellcheck disable=SC2086
    tess render -q $args -o "${TMP:?}/variant" "$SCENE"
    check_status 0
    check_no_tmp "${TMP:?}/variant"
    for f in $IMAGES; do
        cmp -s "$TMP/ref/$f" "${TMP:?}/variant/$f" || WHY+="$f differs from the reference; "
    done
    report "$args gives byte-identical PNGs"
done

echo "== other accepted options"
for args in "--round nearest" "--round down" "--backfaces keep" "--backfaces cull" "--round=nearest --backfaces=keep"; do
    WHY=""
    rm -rf "${TMP:?}/variant"
    # shellcheck disable=SC2086
    tess render -q $args -o "${TMP:?}/variant" "$SCENE"
    check_status 0
    check_pngs "${TMP:?}/variant" $IMAGES
    [ -s "$TMP/stderr" ] && WHY+="wrote to stderr; "
    report "$args renders"
done
WHY=""
rm -rf "${TMP:?}/variant"
tess render -q --round nearest -o "${TMP:?}/variant" "$SCENE"
if cmp -s "$TMP/ref/ok_front.png" "${TMP:?}/variant/ok_front.png"; then
    WHY+="--round nearest gives the same bytes as --round down (the option does nothing?); "
fi
report "--round nearest changes the image"

echo "== output appears only when complete"
# A larger copy of the scene (640x480, one thread) so that the render takes a
# while; the output folder is polled while it runs: whenever a final name
# exists, it must be a complete PNG.
BIG_IMAGES="big_front.png big_side.png"
sed -e 's|<ImageResolution>64 48</ImageResolution>|<ImageResolution>640 480</ImageResolution>|' \
    -e 's|<ImageName>ok_|<ImageName>big_|' \
    -e 's|plyFile="ok_tetra.ply"|plyFile="'"$PWD"'/tests/data/ok_tetra.ply"|' "$SCENE" >"$TMP/big.xml"
WHY=""
rm -rf "$TMP/poll"
mkdir -p "$TMP/poll"
(
    ulimit -c 0
    exec timeout -k 2 "$TIME_LIMIT" "$BIN" render -q -j 1 --tile 8 -o "$TMP/poll" "$TMP/big.xml"
) >"$TMP/stdout" 2>"$TMP/stderr" </dev/null &
pid=$!
seen_tmp=0
polls=0
while kill -0 "$pid" 2>/dev/null; do
    polls=$((polls + 1))
    for f in $BIG_IMAGES; do
        if [ -e "$TMP/poll/$f" ] && ! is_complete_png "$TMP/poll/$f"; then
            # recheck: the file may have been renamed in between the two reads
            is_complete_png "$TMP/poll/$f" || WHY+="$f seen incomplete under its final name; "
        fi
    done
    [ -n "$(find "$TMP/poll" -name '.*.tmp.*' 2>/dev/null)" ] && seen_tmp=1
done
wait "$pid"
RC=$?
check_status 0
check_pngs "$TMP/poll" $BIG_IMAGES
check_no_tmp "$TMP/poll"
report "final names only for complete PNGs ($polls polls, temporary seen: $seen_tmp)"

echo "== quiet without a terminal"
WHY=""
rm -rf "$TMP/nq"
tess render -o "$TMP/nq" "$SCENE"
check_status 0
check_pngs "$TMP/nq" $IMAGES
[ -s "$TMP/stderr" ] && WHY+="wrote $(wc -c <"$TMP/stderr") bytes to stderr; "
report "no -q, stderr a file: a successful render writes nothing to stderr"
WHY=""
rm -rf "$TMP/nq"
tess render -o "$TMP/nq" "$SCENE" "$TMP/big.xml"
check_status 0
check_pngs "$TMP/nq" $IMAGES $BIG_IMAGES
[ -s "$TMP/stderr" ] && WHY+="wrote $(wc -c <"$TMP/stderr") bytes to stderr; "
report "no -q, two scenes, one slow: still nothing on stderr"

echo "== two scenes writing the same ImageName"
# The second scene would overwrite the first one's images: it is refused in
# one line naming its file, the line of the ImageName and the name, and the
# first scene's images stay as they were.
# scenes render in natural order of their paths: a_first.xml, then b_copy.xml
mkdir -p "$TMP/order"
for n in a_first b_copy; do
    sed 's|plyFile="ok_tetra.ply"|plyFile="'"$PWD"'/tests/data/ok_tetra.ply"|' "$SCENE" >"$TMP/order/$n.xml"
done
line=$(grep -n '<ImageName>ok_front.png' "$TMP/order/b_copy.xml" | cut -d: -f1)
WHY=""
rm -rf "$TMP/dup"
tess render -q -o "$TMP/dup" "$TMP/order/b_copy.xml" "$TMP/order/a_first.xml"
check_status 2
check_one_line "b_copy.xml:$line: ImageName 'ok_front.png' of Camera 1"
check_pngs "$TMP/dup" $IMAGES
check_no_tmp "$TMP/dup"
for f in $IMAGES; do
    cmp -s "$TMP/ref/$f" "$TMP/dup/$f" || WHY+="$f was changed by the second scene; "
done
report "second scene reusing ImageNames: exit 2, one line with FILE:LINE, first images kept"

echo "== longest legal ImageName"
# 251 + ".png" = 255 bytes, the most a Linux file name may hold. Either it is
# written (exit 0), or the scene is refused up front like any bad input (exit
# 2, one line naming FILE:LINE of the ImageName); never a failure after the
# render (exit 1), and never a temporary left behind.
long=$(head -c 251 /dev/zero | tr '\0' 'n').png
sed -e "s|<ImageName>ok_front.png</ImageName>|<ImageName>$long</ImageName>|" \
    -e 's|plyFile="ok_tetra.ply"|plyFile="'"$PWD"'/tests/data/ok_tetra.ply"|' "$SCENE" >"$TMP/long.xml"
WHY=""
rm -rf "$TMP/long"
tess render -q -o "$TMP/long" "$TMP/long.xml"
if [ "$RC" -eq 2 ]; then
    check_status 2
    check_one_line "long.xml:$(grep -n "<ImageName>$long" "$TMP/long.xml" | cut -d: -f1): ImageName"
    [ -z "$(ls -A "$TMP/long" 2>/dev/null)" ] || WHY+="refused, yet files were written; "
else
    check_status 0
    check_pngs "$TMP/long" "$long" ok_side.png
fi
check_no_tmp "$TMP/long"
report "a 255-byte ImageName is written (or refused up front with FILE:LINE)"

echo "e2e_cli: $npass passed, $nfail failed"
if [ "$nfail" -ne 0 ]; then
    printf '  failed: %s\n' "${failed[@]}"
    exit 1
fi
exit 0

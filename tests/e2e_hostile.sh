#!/usr/bin/env bash
# tests/e2e_hostile.sh: hostile scene and PLY files against the real binary.
#
# Every row of tests/data/hostile.tsv (file, expected exit status, expected
# message substring) is rendered with `tessera render -q -j 2 -o FRESH_DIR
# tests/data/FILE`, and must:
#   - exit with the expected status (never a signal, never the 10 s timeout),
#   - write exactly one line to stderr, starting "tessera: " and containing
#     the expected substring (which carries FILE:LINE where there is a line,
#     FILE:LINE:COL in a JSON scene),
#   - print no sanitizer report, write nothing to stdout,
#   - leave the output folder empty: no PNG, no temporary.
# Then: a few large or deep files generated here at run time (50 MB token,
# 20 million lines, 100000-deep nesting; in JSON 100000-deep nesting, a 100 MB
# string and a 20-million-number VertexData), special files as the scene or its plyFile
# (FIFOs, /dev/zero, a symbolic link loop, /proc/self/environ), two scenes on one command line where
# one is bad, a check that the committed binary fixtures match their
# generator, and a check that every fixture in tests/data is in the manifest.
#
# Run from the repository root: TESSERA_BIN=build/asan/bin/tessera tests/e2e_hostile.sh
# Environment: TESSERA_BIN (default bin/tessera); TESSERA_TEST_VMEM_KB, the
# address-space limit per run for non-sanitizer builds (default 4 GiB, 0 = none).
# Prints one line per case and a summary; exits 1 if any case failed.
set -u

BIN=${TESSERA_BIN:-bin/tessera}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_hostile: no tessera binary at '${TESSERA_BIN:-bin/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
if [ ! -f tests/data/hostile.tsv ]; then
    echo "e2e_hostile: run me from the repository root (tests/data/hostile.tsv not found)"
    exit 1
fi

TIME_LIMIT=10
VMEM_KB=${TESSERA_TEST_VMEM_KB:-4194304}
# Sanitizer builds reserve terabytes of shadow address space: no ulimit -v there.
if grep -qa '__asan_init' "$BIN" 2>/dev/null; then
    VMEM_KB=0
fi

TMP=$(mktemp -d "${TMPDIR:-/tmp}/tessera_hostile.XXXXXX") || exit 1
trap 'rm -rf "$TMP"' EXIT
trap 'exit 130' INT TERM

npass=0
nfail=0
failed=()

pass() {
    npass=$((npass + 1))
    printf 'ok   %s\n' "$1"
}

fail() {
    nfail=$((nfail + 1))
    failed+=("$1")
    printf 'FAIL %s: %s\n' "$1" "$2"
}

# run OUTDIR ARGS...: runs the binary with its limits; sets RC, leaves
# $TMP/stdout and $TMP/stderr.
run() {
    local out=$1
    shift
    (
        ulimit -c 0
        if [ "$VMEM_KB" != 0 ]; then ulimit -v "$VMEM_KB"; fi
        # not exec: if the binary dies by a signal, this subshell (not the
        # script) reports it, into the captured stderr
        timeout -k 2 "$TIME_LIMIT" "$BIN" render -q -j 2 -o "$out" "$@"
        exit $?
    ) >"$TMP/stdout" 2>"$TMP/stderr" </dev/null
    RC=$?
}

# Number of lines on stderr; a last line without its newline still counts.
stderr_lines() {
    awk 'END { print NR }' "$TMP/stderr"
}

# Common process checks; appends reasons to WHY.
check_process() {
    local want_rc=$1
    if [ "$RC" -eq 124 ] || [ "$RC" -eq 137 ]; then
        WHY+="timed out after ${TIME_LIMIT} s; "
    elif [ "$RC" -gt 128 ]; then
        WHY+="killed by signal $((RC - 128)) (crash); "
    elif [ "$RC" -ne "$want_rc" ]; then
        WHY+="exit status $RC, expected $want_rc; "
    fi
    if grep -Eq 'AddressSanitizer|LeakSanitizer|ThreadSanitizer|runtime error:' "$TMP/stderr"; then
        WHY+="sanitizer report: $(grep -Em1 'Sanitizer|runtime error:' "$TMP/stderr" | cut -c1-160); "
    fi
    if [ -s "$TMP/stdout" ]; then
        WHY+="wrote to stdout: $(head -c 120 "$TMP/stdout" | tr '\n' ' '); "
    fi
}

# One-line diagnostic containing MSG.
check_message() {
    local msg=$1 n
    n=$(stderr_lines)
    if [ "$n" -ne 1 ]; then
        WHY+="$n lines on stderr, expected 1; "
    fi
    if ! grep -Fq -- "$msg" "$TMP/stderr"; then
        WHY+="message lacks '$msg'; "
    fi
    # scene errors start "tessera: ", errors in the arguments "tessera render: "
    if [ "$n" -ge 1 ] && ! head -n1 "$TMP/stderr" | grep -Eq '^tessera( render)?: '; then
        WHY+="message does not start with 'tessera: '; "
    fi
}

check_empty_dir() {
    local left
    left=$(ls -A "$1" 2>/dev/null | head -5 | tr '\n' ' ')
    if [ -n "$left" ]; then
        WHY+="left files in the output folder: $left; "
    fi
}

report() {
    local name=$1
    if [ -z "$WHY" ]; then
        pass "$name"
    else
        fail "$name" "${WHY%; }
       stderr: $(head -c 300 "$TMP/stderr" | tr '\n' '|')"
    fi
}

# hostile_case NAME PATH WANT_RC WANT_MSG
hostile_case() {
    local name=$1 path=$2 want_rc=$3 msg=$4 out
    out=$(mktemp -d "$TMP/out.XXXXXX")
    run "$out" "$path"
    WHY=""
    check_process "$want_rc"
    check_message "$msg"
    check_empty_dir "$out"
    report "$name"
    rm -rf "$out"
}

# PNG signature: 89 50 4E 47 0D 0A 1A 0A
is_png() {
    [ -f "$1" ] && [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ]
}

echo "== hostile fixtures (tests/data/hostile.tsv) against $BIN"
nrows=0
while IFS=$'\t' read -r file want_rc msg; do
    case "$file" in '' | '#'*) continue ;; esac
    nrows=$((nrows + 1))
    hostile_case "$file" "tests/data/$file" "$want_rc" "$msg"
done <tests/data/hostile.tsv

echo "== the manifest itself"
WHY=""
if [ "$nrows" -lt 36 ]; then
    WHY+="only $nrows cases in hostile.tsv (at least 36 expected); "
fi
# every fixture is in the manifest, and every manifest file exists
for f in tests/data/*.xml tests/data/*.json; do
    [ -e "$f" ] || continue
    b=$(basename "$f")
    case "$b" in ok_* | anim_* | farm_*) continue ;; esac # valid scenes of other tests
    if ! cut -f1 tests/data/hostile.tsv | grep -qxF "$b"; then
        WHY+="$b is not in hostile.tsv; "
    fi
done
while IFS=$'\t' read -r file _ _; do
    case "$file" in '' | '#'* | does_not_exist.xml) continue ;; esac
    [ -e "tests/data/$file" ] || WHY+="tests/data/$file is missing; "
done <tests/data/hostile.tsv
report "hostile.tsv lists every fixture ($nrows cases)"

WHY=""
mkdir -p "$TMP/regen"
if ! bash tests/data/make_binary_fixtures.sh "$TMP/regen" >/dev/null 2>"$TMP/stderr"; then
    WHY+="make_binary_fixtures.sh failed; "
else
    for f in $(cd "$TMP/regen" && find . -type f | sort); do
        cmp -s "$TMP/regen/$f" "tests/data/$f" || WHY+="tests/data/${f#./} differs from its generator; "
    done
fi
report "committed binary fixtures match make_binary_fixtures.sh"

echo "== large and deep files generated at run time"
G="$TMP/gen"
mkdir -p "$G"
# A valid scene split around its VertexData body: 34 lines, then line 35
# opens VertexData with three vertices, then the generated body, then the tail.
scene_head() {
    cat <<'EOF'
<Scene>
    <MaxRecursionDepth>1</MaxRecursionDepth>
    <BackgroundColor>0 0 0</BackgroundColor>
    <Cameras>
        <Camera id="1">
            <Position>0 0 0</Position>
            <Gaze>0 0 -1</Gaze>
            <Up>0 1 0</Up>
            <NearPlane>-1 1 -0.75 0.75</NearPlane>
            <NearDistance>1</NearDistance>
            <ImageResolution>64 48</ImageResolution>
            <ImageName>generated.png</ImageName>
        </Camera>
    </Cameras>
    <Lights>
        <AmbientLight>25 25 25</AmbientLight>
        <PointLight id="1">
            <Position>0 4 0</Position>
            <Intensity>1000 1000 1000</Intensity>
        </PointLight>
    </Lights>
    <Materials>
        <Material id="1">
            <AmbientReflectance>1 1 1</AmbientReflectance>
            <DiffuseReflectance>0.5 0.5 0.5</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
    </Materials>
    <Objects>
        <Mesh id="1">
            <Material>1</Material>
            <Faces>1 2 3</Faces>
        </Mesh>
    </Objects>
EOF
    printf '    <VertexData>-1 -1 -5 1 -1 -5 0 1 -5 '
}
scene_tail() {
    printf '</VertexData>\n</Scene>\n'
}
# 50 MB garbage token in VertexData, on line 35
{
    scene_head
    head -c 50000000 /dev/zero | tr '\0' 'x'
    scene_tail
} >"$G/huge_token.xml"
hostile_case "huge_token.xml (50 MB token)" "$G/huge_token.xml" 2 \
    "huge_token.xml:35: VertexData: 'xxxxxxxxxx"
# 20 million newlines, then garbage on line 35 + 20000000
{
    scene_head
    head -c 20000000 /dev/zero | tr '\0' '\n'
    printf 'garbage'
    scene_tail
} >"$G/huge_lines.xml"
hostile_case "huge_lines.xml (20 million lines)" "$G/huge_lines.xml" 2 \
    "huge_lines.xml:20000035: VertexData: 'garbage' is not a number"
# a 10 MB id attribute
{
    printf '<Scene>\n<Objects>\n<Mesh id="'
    head -c 10000000 /dev/zero | tr '\0' '7'
    printf '"/>\n</Objects>\n</Scene>\n'
} >"$G/huge_id.xml"
hostile_case "huge_id.xml (10 MB attribute)" "$G/huge_id.xml" 2 \
    "huge_id.xml:3: id of Mesh: 7777777777"
# 100000 nested elements inside <Scene>, well-formed, no camera
{
    printf '<Scene>'
    head -c 100000 /dev/zero | sed 's/\x0/<Nest>/g'
    head -c 100000 /dev/zero | sed 's/\x0/<\/Nest>/g'
    printf '</Scene>\n'
} >"$G/deep_100k.xml"
hostile_case "deep_100k.xml (100000-deep chain)" "$G/deep_100k.xml" 2 \
    "deep_100k.xml:1: the scene has no Camera"
# one million start tags, never closed
{
    printf '<Scene>'
    head -c 1000000 /dev/zero | sed 's/\x0/<N>/g'
} >"$G/deep_unclosed_1m.xml"
hostile_case "deep_unclosed_1m.xml (1000000 unclosed tags)" "$G/deep_unclosed_1m.xml" 2 \
    "deep_unclosed_1m.xml:1: malformed XML"
rm -f "$G"/*.xml
# The same in JSON. A valid scene in three pieces: line 14 opens the ImageName
# string, line 34 the VertexData string (after four vertices, 12 numbers).
json_head() {
    cat <<'EOF'
{
  "Scene": {
    "MaxRecursionDepth": "1",
    "BackgroundColor": "0 0 0",
    "Cameras": {
      "Camera": {
        "_id": "1",
        "Position": "0 0 0",
        "Gaze": "0 0 -1",
        "Up": "0 1 0",
        "NearPlane": "-1 1 -0.75 0.75",
        "NearDistance": "1",
        "ImageResolution": "16 12",
EOF
    printf '        "ImageName": "'
}
json_mid() {
    cat <<'EOF'
generated.png"
      }
    },
    "Lights": {
      "AmbientLight": "25 25 25",
      "PointLight": {"_id": "1", "Position": "0 4 0", "Intensity": "1000 1000 1000"}
    },
    "Materials": {
      "Material": {
        "_id": "1",
        "AmbientReflectance": "1 1 1",
        "DiffuseReflectance": "0.5 0.5 0.5",
        "SpecularReflectance": "0 0 0"
      }
    },
    "Objects": {
      "Sphere": {"_id": "1", "Material": "1", "Center": "4", "Radius": "0.5"}
    },
    "VertexData": {
      "_type": "xyz",
EOF
    printf '      "_data": "-1 -1 -5 1 -1 -5 0 1 -5 0 0 -5'
}
json_tail() {
    printf '"\n    }\n  }\n}\n'
}
# 100000 "[", never closed: jansson stops at its depth limit (2048)
head -c 100000 /dev/zero | tr '\0' '[' >"$G/json_deep_100k.json"
hostile_case "json_deep_100k.json (100000 unclosed [)" "$G/json_deep_100k.json" 2 \
    "json_deep_100k.json:1:2049: malformed JSON: maximum parsing depth reached"
# 100000 nested objects under "Scene" on line 2, closed
{
    printf '{"Scene": {\n  "N": '
    head -c 100000 /dev/zero | sed 's/\x0/{"N": /g'
    printf 'null'
    head -c 100001 /dev/zero | tr '\0' '}'
    printf '}\n'
} >"$G/json_deep_objects_100k.json"
hostile_case "json_deep_objects_100k.json (100000-deep objects)" \
    "$G/json_deep_objects_100k.json" 2 \
    "json_deep_objects_100k.json:2:12284: malformed JSON: maximum parsing depth reached"
# a 100 MB ImageName
{
    json_head
    head -c 100000000 /dev/zero | tr '\0' 'x'
    json_mid
    json_tail
} >"$G/json_imagename_100mb.json"
hostile_case "json_imagename_100mb.json (100 MB string)" "$G/json_imagename_100mb.json" 2 \
    "json_imagename_100mb.json:14:22: ImageName of Camera 1 is too long"
# 20000000 numbers in one VertexData string (40 MB on line 34): not a multiple
# of 3. Columns saturate at 2^20 - 1 (core/scene_json.h).
{
    json_head
    json_mid
    yes ' 1' | head -n 19999988 | tr -d '\n'
    json_tail
} >"$G/json_vertexdata_20m.json"
hostile_case "json_vertexdata_20m.json (20 million numbers)" "$G/json_vertexdata_20m.json" 2 \
    "json_vertexdata_20m.json:34:1048575: VertexData has 20000000 numbers, not a multiple of 3"
# 20 million numbers as a JSON array (40 MB): refused by count before any tree is
# built (a tree would take about 400 bytes a value)
{
    printf '{"Scene": {"VertexData": ['
    yes '1,' | head -n 19999999 | tr -d '\n'
    printf '1]}}\n'
} >"$G/json_array_20m.json"
hostile_case "json_array_20m.json (an array of 20 million numbers)" "$G/json_array_20m.json" 2 \
    "json_array_20m.json:1:1048575: more than 2097152 JSON values"
rm -f "$G"/*.json

echo "== special files as the scene or its plyFile"
# Anything but a regular file is refused before a byte is read (a FIFO without a
# writer would wait forever; /dev/zero would be read to the size limit).
mkfifo "$G/fifo.xml" "$G/fifo.ply"
hostile_case "a FIFO as the scene" "$G/fifo.xml" 2 "fifo.xml is a FIFO, not a regular file"
sed 's|<Faces plyFile="ok_tetra.ply"/>|<Faces plyFile="fifo.ply"/>|' tests/data/ok_scene.xml >"$G/ply_fifo.xml"
grep -q 'plyFile="fifo.ply"' "$G/ply_fifo.xml" || echo "note: tests/data/ok_scene.xml changed: no plyFile to replace"
hostile_case "a FIFO as the plyFile" "$G/ply_fifo.xml" 2 "fifo.ply is a FIFO, not a regular file"
sed 's|<Faces plyFile="ok_tetra.ply"/>|<Faces plyFile="/dev/zero"/>|' tests/data/ok_scene.xml >"$G/ply_zero.xml"
hostile_case "/dev/zero as the plyFile" "$G/ply_zero.xml" 2 "/dev/zero is a character device, not a regular file"
hostile_case "/dev/zero as the scene" /dev/zero 2 "/dev/zero is a character device, not a regular file"
ln -s "$G/loop_b.xml" "$G/loop_a.xml"
ln -s "$G/loop_a.xml" "$G/loop_b.xml"
hostile_case "a symbolic link loop as the scene" "$G/loop_a.xml" 2 "loop_a.xml: Too many levels of symbolic links"
# a file the kernel makes as it is read: st_size 0, but not empty
hostile_case "/proc/self/environ as the scene" /proc/self/environ 2 "/proc/self/environ:1: malformed XML"
rm -f "$G"/fifo.* "$G"/loop_*.xml "$G"/ply_*.xml

echo "== several scenes on one command line"
# bad then good: exit 2, the bad one reported in one line, the good one's PNGs written
two_scenes() {
    local name=$1 want_lines=$2
    shift 2
    local out
    out=$(mktemp -d "$TMP/out.XXXXXX")
    run "$out" "$@"
    WHY=""
    check_process 2
    local n
    n=$(stderr_lines)
    [ "$n" -eq "$want_lines" ] || WHY+="$n lines on stderr, expected $want_lines; "
    grep -Fq 'bad_material_ref.xml:44: Material 7 referenced by Mesh 3 is not defined' "$TMP/stderr" ||
        WHY+="the bad scene's message is missing; "
    for png in ok_front.png ok_side.png; do
        is_png "$out/$png" || WHY+="$png missing or not a PNG; "
    done
    local extra
    # shellcheck disable=SC2010  # names here are ours, plain ASCII
    extra=$(ls -A "$out" | grep -vx -e ok_front.png -e ok_side.png | head -3 | tr '\n' ' ')
    [ -z "$extra" ] || WHY+="unexpected files in the output folder: $extra; "
    report "$name"
    rm -rf "$out"
}
two_scenes "bad scene, then good scene" 1 tests/data/bad_material_ref.xml tests/data/ok_scene.xml
two_scenes "good scene, then bad scene" 1 tests/data/ok_scene.xml tests/data/bad_material_ref.xml
two_scenes "bad, good, missing file: one line per bad scene" 2 \
    tests/data/bad_material_ref.xml tests/data/ok_scene.xml tests/data/does_not_exist.xml

echo "e2e_hostile: $npass passed, $nfail failed"
if [ "$nfail" -ne 0 ]; then
    printf '  failed: %s\n' "${failed[@]}"
    exit 1
fi
exit 0

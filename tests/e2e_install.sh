#!/usr/bin/env bash
# tests/e2e_install.sh: Tessera installed like a Debian program, end to end.
#
#   1. make install DESTDIR=... PREFIX=/usr puts exactly the programs (0755), the man page,
#      the bash completion and the systemd units (0644) where they belong, folders 0755;
#      the programs are the build's bytes, the units name /usr/bin/tessera (and
#      /usr/local/bin/tessera with the default PREFIX); the installed binary, run from
#      another folder, renders scenes/quick.xml to the bytes $TESSERA_BIN writes (the
#      installed tessera-imgdiff agrees); make uninstall leaves no file behind.
#   2. man/tessera.1: `man --warnings -l` (and lintian's form of it) prints no warning;
#      every command of `tessera help` has a section of its own, every section is a
#      command, and every option of each `tessera COMMAND --help` is named in its
#      command's section (or under CLIENT OPTIONS, for the clients of a service).
#   3. systemd-analyze verify on both installed units and an instance of the worker's,
#      with the installed binary's path: no error and no warning; a copy with an unknown
#      setting is caught. Skipped, visibly, without systemd-analyze.
#   4. contrib/bash-completion/tessera: bash -n; sourced in a bare bash, its function
#      offers exactly the commands of `tessera help` ("tessera s" -> serve submit), for
#      each command every option of its --help and none its man section lacks, the
#      values of --round, and scene files and folders (not other files) for a SCENE.
#   5. The units' ExecStart= lines, expanded as systemd expands them (Environment=, the
#      example confs of contrib/systemd as EnvironmentFile=, LoadCredential= files copied
#      into a credentials folder, $STATE_DIRECTORY, %i, %H), with the keys laid out as
#      contrib/systemd/README.md says: the service and a worker started so, and a job
#      submitted with CURVE keys, give the bytes of tessera render; the worker's cache
#      is its state folder; both exit 0 on SIGTERM.
# The sanitizer build (TESSERA_BIN=build/asan/bin/tessera) runs the same cases with that
# build installed (make install V=asan) and time bounds x 5. A TESSERA_BIN that is not a
# build of this tree skips case 1 (it cannot be installed) and runs the units of
# contrib/systemd with it. Whole script on two cores: 5 s (release), 6.5 s (asan).
#
# Run from the repository root after make: tests/e2e_install.sh; TESSERA_BIN as for the
# other scripts; TESSERA_INSTALL_CASES (e.g. "2 4") to run only those cases,
# TESSERA_TEST_KEEP=1 to keep the logs. Exits 1 if any case failed.
# shellcheck disable=SC2317  # functions reached through run_case "$fn"
set -u

BINDIR=${TESSERA_BINDIR:-bin}
BIN=${TESSERA_BIN:-$BINDIR/tessera}
case "$BIN" in
*/*) BIN="$(cd "$(dirname "$BIN")" 2>/dev/null && pwd)/$(basename "$BIN")" ;;
*) BIN=$(command -v "$BIN") ;;
esac
if [ ! -x "$BIN" ]; then
    echo "e2e_install: no tessera binary at '${TESSERA_BIN:-$BINDIR/tessera}' (build it, or set TESSERA_BIN)"
    exit 1
fi
if [ ! -f man/tessera.1 ] || [ ! -f scenes/quick.xml ] || [ ! -f Makefile ]; then
    echo "e2e_install: run me from the repository root"
    exit 1
fi
ROOT=$PWD
MAN=$ROOT/man/tessera.1
COMPLETION=$ROOT/contrib/bash-completion/tessera
SCALE=1
grep -qa '__asan_init' "$BIN" 2>/dev/null && SCALE=5
T_STOP=$((5 * SCALE))
T_JOB=$((60 * SCALE))
# the build variant whose programs `make install` installs: the one TESSERA_BIN is
case "$(dirname "$BIN")" in
"$ROOT/bin") VARIANT=release ;;
"$ROOT/build/asan/bin") VARIANT=asan ;;
"$ROOT/build/tsan/bin") VARIANT=tsan ;;
*) VARIANT="" ;;
esac
BUILD_BINDIR=$(dirname "$BIN")
TOOLS=()
for f in tools/*.c; do
    f=${f##*/}
    TOOLS+=("tessera-${f%.c}")
done
export LC_ALL=C # one collation for sort and comm

PROCS_NAME=e2e_install
PROCS_CASES=${TESSERA_INSTALL_CASES:-}
# shellcheck source=tests/procs.sh
. "$(dirname "$0")/procs.sh"

# ---- helpers ----------------------------------------------------------------

# make_install DEST [make arguments...]: make install of $VARIANT into DEST; fails (with
# WHY) if the build is older than its sources, since installing would then build it
make_install() {
    local dest=$1
    shift
    local rel=${BUILD_BINDIR#"$ROOT"/} # make's targets are relative to the tree
    if ! make -q -C "$ROOT" V="$VARIANT" "$rel/tessera" "${TOOLS[@]/#/$rel/}" >/dev/null 2>&1; then
        WHY+="the $VARIANT build is older than its sources: run make${VARIANT:+ V=$VARIANT} first; "
        return 1
    fi
    if ! make -s --no-print-directory -C "$ROOT" install V="$VARIANT" DESTDIR="$dest" "$@" \
        >"$CD/install.out" 2>"$CD/install.log"; then
        WHY+="make install $* failed: $(oneline "$CD/install.log"); "
        return 1
    fi
}

# install_units: UNITS_DIR, the units installed by make install PREFIX=/usr into the
# case's folder, UNITS_EXEC the program they name (/usr/bin/tessera) and UNITS_BIN where
# it was installed; for a TESSERA_BIN that is not a build of this tree, the units of
# contrib/systemd, their /usr/local/bin/tessera and TESSERA_BIN
install_units() {
    if [ -z "$VARIANT" ]; then
        echo "note: $BIN is not a build of this tree: the units of contrib/systemd run it"
        UNITS_DIR=$ROOT/contrib/systemd UNITS_EXEC=/usr/local/bin/tessera UNITS_BIN=$BIN
        return 0
    fi
    make_install "$CD/root" PREFIX=/usr || return 1
    UNITS_DIR=$CD/root/usr/lib/systemd/system UNITS_EXEC=/usr/bin/tessera
    UNITS_BIN=$CD/root/usr/bin/tessera
}

# help_cmds: the commands `tessera help` lists, one a line
help_cmds() {
    help_text help | awk '/^  [a-z]/ {
        s = $0; sub(/^  /, "", s); sub(/  .*/, "", s)
        n = split(s, part, /, /)
        for (i = 1; i <= n; i++) { split(part[i], w, " "); print w[1] }
    }'
}

# help_text COMMAND: `tessera COMMAND --help` (`tessera help` for help), read once
help_text() {
    local f=$TMP/help.$1
    if [ ! -f "$f" ]; then
        if [ "$1" = help ]; then "$BIN" help; else "$BIN" "$1" --help; fi >"$f" 2>/dev/null
    fi
    cat "$f"
}

# help_opts COMMAND: the options `tessera COMMAND --help` names in its usage lines and
# in its option lines (those indented at most 8 columns), one a line, sorted; read once
help_opts() {
    local f=$TMP/opts.$1
    [ -f "$f" ] || s_help_opts "$1" >"$f"
    cat "$f"
}
s_help_opts() {
    help_text "$1" | awk '
        /^usage:/ { u = 1 }
        u && /^$/ { u = 0 }
        {
            spec = ""
            if (u) spec = $0
            else if (match($0, /^ +-/) && RLENGTH <= 9) {
                spec = $0; sub(/^ +/, "", spec); sub(/  .*/, "", spec)
            }
            n = split(spec, w, /[][ |,:]+/)
            for (i = 1; i <= n; i++) if (w[i] ~ /^--?[A-Za-z][A-Za-z0-9-]*$/) print w[i]
        }' | sort -u
}

# is_client COMMAND: a client of a service (its --help has --to and --server-key)
is_client() {
    help_opts "$1" >/dev/null
    grep -qx -- --to "$TMP/opts.$1" && grep -qx -- --server-key "$TMP/opts.$1"
}

# man_split DIR: the man page's sections into DIR: cmd.NAME for each .SS under COMMANDS,
# client for CLIENT OPTIONS, as plain text (\- made -, font changes and \& dropped)
man_split() {
    mkdir -p "$1"
    awk -v dir="$1" '
        /^\.SH/ { sh = $0; sub(/^\.SH +/, "", sh); gsub(/"/, "", sh); ss = ""; next }
        /^\.SS/ { ss = $0; sub(/^\.SS +/, "", ss); gsub(/"/, "", ss)
                  if (sh == "COMMANDS") print ss >> (dir "/names"); next }
        sh == "COMMANDS" && ss != "" { print > (dir "/cmd." ss) }
        sh == "CLIENT OPTIONS" { print > (dir "/client") }' "$MAN"
    sed -i -e 's/\\-/-/g' -e 's/\\f[BIRP]//g' -e 's/\\f(..//g' -e 's/\\&//g' "$1"/cmd.* "$1"/client
}

# man_opts DIR COMMAND: the options named in COMMAND's section (and CLIENT OPTIONS for a
# client of a service), one a line, sorted
man_opts() {
    local files=("$1/cmd.$2")
    is_client "$2" && files+=("$1/client")
    cat "${files[@]}" 2>/dev/null | tr -c 'A-Za-z0-9-' '\n' | grep -E '^--?[A-Za-z][A-Za-z0-9-]*$' | sort -u
}

# missing A B: the lines of file A absent from file B, space-separated
missing() {
    comm -23 "$1" "$2" | tr '\n' ' ' | sed 's/ $//'
}

# ---- 1. make install, make uninstall ----------------------------------------
case_install() {
    if [ -z "$VARIANT" ]; then
        echo "skip: 1. $BIN is not a build of this tree: make install installs only those"
        INFO="skipped: TESSERA_BIN is not a build of this tree"
        return
    fi
    local dest=$CD/root f want got mode
    make_install "$dest" PREFIX=/usr || return
    local files=(usr/bin/tessera "${TOOLS[@]/#/usr/bin/}" usr/share/man/man1/tessera.1 usr/share/bash-completion/completions/tessera
        usr/lib/systemd/system/tessera-worker@.service usr/lib/systemd/system/tessera-serve.service)
    printf '%s\n' "${files[@]}" | sort >"$CD/want"
    (cd "$dest" && find . ! -type d | sed 's|^\./||' | sort) >"$CD/got"
    want=$(missing "$CD/want" "$CD/got")
    got=$(missing "$CD/got" "$CD/want")
    [ -z "$want" ] || WHY+="not installed: $want; "
    [ -z "$got" ] || WHY+="installed but not expected: $got; "
    for f in "${files[@]}"; do
        [ -f "$dest/$f" ] || continue
        mode=$(stat -c %a "$dest/$f")
        case $f in
        usr/bin/*) [ "$mode" = 755 ] || WHY+="$f has mode $mode, expected 755; " ;;
        *) [ "$mode" = 644 ] || WHY+="$f has mode $mode, expected 644; " ;;
        esac
        [ "$(stat -c %U "$dest/$f")" = "$(id -un)" ] || WHY+="$f is not owned by the installer; "
    done
    local bad
    bad=$(find "$dest" -type d ! -perm 0755 | sed "s|^$dest/||" | head -3 | tr '\n' ' ')
    [ -z "$bad" ] || WHY+="folders not 0755: $bad; "
    cmp -s "$BIN" "$dest/usr/bin/tessera" || WHY+="the installed tessera differs from $BIN; "
    for f in "${TOOLS[@]}"; do
        cmp -s "$BUILD_BINDIR/$f" "$dest/usr/bin/$f" || WHY+="the installed $f differs from the build's; "
    done
    cmp -s "$MAN" "$dest/usr/share/man/man1/tessera.1" || WHY+="the installed man page differs; "
    cmp -s "$COMPLETION" "$dest/usr/share/bash-completion/completions/tessera" ||
        WHY+="the installed completion differs; "
    for f in "$dest"/usr/lib/systemd/system/*.service; do
        grep -q '^ExecStart=/usr/bin/tessera ' "$f" || WHY+="$(basename "$f") does not run /usr/bin/tessera; "
        ! grep -q /usr/local "$f" || WHY+="$(basename "$f") still names /usr/local; "
    done
    # the default PREFIX
    make_install "$CD/root2" || return
    [ -x "$CD/root2/usr/local/bin/tessera" ] || WHY+="PREFIX=/usr/local: no usr/local/bin/tessera; "
    [ -f "$CD/root2/usr/local/share/man/man1/tessera.1" ] || WHY+="PREFIX=/usr/local: no man page; "
    grep -q '^ExecStart=/usr/local/bin/tessera ' "$CD/root2/usr/local/lib/systemd/system/tessera-serve.service" 2>/dev/null ||
        WHY+="PREFIX=/usr/local: tessera-serve.service does not run /usr/local/bin/tessera; "
    # the installed binary renders, from a folder of its own, what the build renders
    mkdir -p "$CD/elsewhere"
    (cd "$CD/elsewhere" && timeout $((30 * SCALE)) "$dest/usr/bin/tessera" render -q -o out \
        "$ROOT/scenes/quick.xml") >"$CD/render_installed.out" 2>"$CD/render_installed.err" ||
        WHY+="the installed tessera failed to render quick.xml: $(oneline "$CD/render_installed.err"); "
    timeout $((30 * SCALE)) "$BIN" render -q -o "$CD/ref" scenes/quick.xml >"$CD/render_ref.out" 2>"$CD/render_ref.err" ||
        WHY+="$BIN failed to render quick.xml: $(oneline "$CD/render_ref.err"); "
    check_same "$CD/elsewhere/out" "$CD/ref"
    if [ -f "$CD/elsewhere/out/quick.png" ] && [ -f "$CD/ref/quick.png" ]; then
        "$dest/usr/bin/tessera-imgdiff" "$CD/elsewhere/out/quick.png" "$CD/ref/quick.png" \
            >"$CD/imgdiff.out" 2>"$CD/imgdiff.err" ||
            WHY+="the installed tessera-imgdiff says the images differ: $(oneline "$CD/imgdiff.out"); "
    fi
    # make uninstall
    if ! make -s --no-print-directory -C "$ROOT" uninstall V="$VARIANT" DESTDIR="$dest" PREFIX=/usr \
        >"$CD/uninstall.out" 2>"$CD/uninstall.log"; then
        WHY+="make uninstall failed: $(oneline "$CD/uninstall.log"); "
    fi
    got=$(cd "$dest" && find . ! -type d | sed 's|^\./||' | head -3 | tr '\n' ' ')
    [ -z "$got" ] || WHY+="make uninstall left: $got; "
    INFO="${#files[@]} files; $NSAME of $NWANT images identical"
}

# ---- 2. the man page ----------------------------------------------------------
case_man() {
    local c n=0 nopt=0 m
    if command -v man >/dev/null 2>&1; then
        man --warnings -l "$MAN" >/dev/null 2>"$CD/man.err" || WHY+="man -l failed; "
        [ ! -s "$CD/man.err" ] || WHY+="man --warnings: $(oneline "$CD/man.err"); "
        # as lintian runs it
        LC_ALL=C.UTF-8 MANROFFSEQ='' MANWIDTH=80 man --warnings -E UTF-8 -l -Tutf8 -Z "$MAN" \
            >/dev/null 2>"$CD/man_lintian.err"
        [ ! -s "$CD/man_lintian.err" ] || WHY+="man --warnings (as lintian): $(oneline "$CD/man_lintian.err"); "
    elif command -v groff >/dev/null 2>&1; then
        echo "note: 2: no man (Debian package man-db): groff -man -ww checks the page instead"
        groff -man -ww -z "$MAN" 2>"$CD/man.err"
        [ ! -s "$CD/man.err" ] || WHY+="groff -ww: $(oneline "$CD/man.err"); "
        INFO="groff, no man"
    else
        echo "skip: 2. no man and no groff (Debian packages man-db, groff-base): warnings not checked"
        INFO="warnings not checked: no man, no groff"
    fi
    man_split "$CD/sections"
    help_cmds | sort -u >"$CD/help_cmds"
    sort -u "$CD/sections/names" >"$CD/man_cmds" 2>/dev/null
    n=$(wc -l <"$CD/help_cmds")
    [ "$n" -ge 15 ] || WHY+="only $n commands read from tessera help: $(tr '\n' ' ' <"$CD/help_cmds"); "
    m=$(missing "$CD/help_cmds" "$CD/man_cmds")
    [ -z "$m" ] || WHY+="commands of tessera help without a section in the man page: $m; "
    m=$(missing "$CD/man_cmds" "$CD/help_cmds")
    [ -z "$m" ] || WHY+="man page sections that are not commands of tessera help: $m; "
    while IFS= read -r c; do
        [ "$c" = help ] && continue
        help_opts "$c" >"$CD/help_opts.$c"
        man_opts "$CD/sections" "$c" >"$CD/man_opts.$c"
        nopt=$((nopt + $(wc -l <"$CD/help_opts.$c")))
        m=$(missing "$CD/help_opts.$c" "$CD/man_opts.$c")
        [ -z "$m" ] || WHY+="tessera $c --help options the man page does not name there: $m; "
    done <"$CD/help_cmds"
    [ "$(wc -l <"$CD/help_opts.render" 2>/dev/null || echo 0)" -ge 20 ] ||
        WHY+="fewer than 20 options read from tessera render --help; "
    INFO="${INFO:+$INFO; }$n commands, $nopt options"
}

# ---- 3. systemd-analyze verify --------------------------------------------------
case_verify() {
    if ! command -v systemd-analyze >/dev/null 2>&1; then
        echo "skip: 3. no systemd-analyze here (Debian package systemd): the units are not verified"
        INFO="skipped: no systemd-analyze"
        return
    fi
    local u units=()
    install_units || return
    # the units, running the binary where it is (verify checks that ExecStart's program
    # exists and is executable); no running systemd is needed
    mkdir -p "$CD/units"
    for u in "$UNITS_DIR"/*.service; do
        sed "s|$UNITS_EXEC|$UNITS_BIN|g" "$u" >"$CD/units/$(basename "$u")"
        units+=("$CD/units/$(basename "$u")")
    done
    [ "${#units[@]}" = 2 ] || WHY+="${#units[@]} units installed, expected 2; "
    units+=("$CD/units/tessera-worker@farm.service") # an instance, from the template beside it
    (cd "$CD/units" && timeout $((20 * SCALE)) systemd-analyze verify --man=no "${units[@]}") \
        >"$CD/verify.out" 2>&1
    local rc=$?
    [ "$rc" = 0 ] || WHY+="systemd-analyze verify exit status $rc; "
    [ ! -s "$CD/verify.out" ] || WHY+="systemd-analyze verify: $(oneline "$CD/verify.out" 600); "
    # a check that can fail: an unknown setting is reported
    mkdir -p "$CD/broken"
    sed 's/^Nice=19$/Nice=19\nNoSuchSetting=1/' "$CD/units/tessera-worker@.service" >"$CD/broken/tessera-worker@.service"
    (cd "$CD/broken" && timeout $((20 * SCALE)) systemd-analyze verify --man=no \
        "$CD/broken/tessera-worker@farm.service") >"$CD/broken.out" 2>&1
    grep -q NoSuchSetting "$CD/broken.out" || WHY+="systemd-analyze verify did not report an unknown setting; "
    INFO="$(systemd-analyze --version | head -1 | cut -d' ' -f1-2)"
}

# ---- 4. bash completion -----------------------------------------------------------
case_completion() {
    local c m n=0
    if ! bash -n "$COMPLETION" 2>"$CD/bash_n.err"; then
        WHY+="bash -n: $(oneline "$CD/bash_n.err"); "
        return
    fi
    man_split "$CD/sections"
    # complete WORDS...: what the completion offers for the command line WORDS (the last
    # one being completed), one a line, sorted; in a bash of its own, without rc files
    complete_words() {
        (cd "${COMPLETE_CWD:-$CD}" && bash --norc --noprofile -c '
            . "$1" || exit 9
            shift
            COMP_WORDS=("$@")
            COMP_CWORD=$(($# - 1))
            COMP_LINE="$*"
            COMP_POINT=${#COMP_LINE}
            _tessera tessera "${COMP_WORDS[COMP_CWORD]}" "${COMP_WORDS[COMP_CWORD - 1]}" || exit 8
            printf "%s\n" "${COMPREPLY[@]}"' complete "$COMPLETION" "$@") 2>>"$CD/complete.err" |
            sed '/^$/d' | sort -u
    }
    m=$(complete_words tessera s | tr '\n' ' ')
    [ "$m" = "serve submit " ] || WHY+="'tessera s' offers '$m', expected 'serve submit'; "
    help_cmds | sort -u >"$CD/help_cmds"
    complete_words tessera "" >"$CD/offered_cmds"
    cmp -s "$CD/help_cmds" "$CD/offered_cmds" ||
        WHY+="the commands offered differ from tessera help's: missing $(missing "$CD/help_cmds" "$CD/offered_cmds"), extra $(missing "$CD/offered_cmds" "$CD/help_cmds"); "
    while IFS= read -r c; do
        [ "$c" = help ] && continue
        help_opts "$c" >"$CD/help_opts.$c"
        man_opts "$CD/sections" "$c" >"$CD/man_opts.$c"
        complete_words tessera "$c" - >"$CD/offered.$c"
        n=$((n + $(wc -l <"$CD/offered.$c")))
        m=$(missing "$CD/help_opts.$c" "$CD/offered.$c")
        [ -z "$m" ] || WHY+="tessera $c: options of its --help not offered: $m; "
        m=$(missing "$CD/offered.$c" "$CD/man_opts.$c")
        [ -z "$m" ] || WHY+="tessera $c: options offered that its man section does not name: $m; "
    done <"$CD/help_cmds"
    m=$(complete_words tessera render --round "" | tr '\n' ' ')
    [ "$m" = "down nearest " ] || WHY+="'render --round' offers '$m'; "
    mkdir -p "$CD/sc/frames"
    touch "$CD/sc/a.xml" "$CD/sc/b.json" "$CD/sc/c.txt" "$CD/sc/frames/f1.xml"
    m=$(COMPLETE_CWD=$CD/sc complete_words tessera render -o out "" | tr '\n' ' ')
    [ "$m" = "a.xml b.json frames " ] || WHY+="'render -o out' offers '$m', expected 'a.xml b.json frames'; "
    m=$(COMPLETE_CWD=$CD/sc complete_words tessera render --output out | tr '\n' ' ')
    [ -z "$m" ] || WHY+="'render --output out' (no folder 'out') offers '$m'; "
    m=$(COMPLETE_CWD=$CD/sc complete_words tessera submit fr | tr '\n' ' ')
    [ "$m" = "frames " ] || WHY+="'submit fr' offers '$m', expected 'frames'; "
    [ ! -s "$CD/complete.err" ] || WHY+="the completion wrote to stderr: $(oneline "$CD/complete.err"); "
    INFO="$n options offered"
}

# ---- 5. the units' command lines, run ------------------------------------------------
# unit_exec UNIT INSTANCE ETC STATE CREDS: EXEC, the words systemd would run for UNIT's
# ExecStart= (lines joined at a trailing backslash), with /etc/tessera read from ETC:
# Environment= then EnvironmentFile= into the environment, LoadCredential= files copied
# into CREDS (mode 0400, $CREDENTIALS_DIRECTORY), StateDirectory= made under STATE
# ($STATE_DIRECTORY), %i and %H replaced; "${VAR}" is the value as one word, a word
# "$VAR" the value split at white space. Fails (with WHY) on what it does not handle.
unit_exec() {
    local unit=$1 inst=$2 etc=$3 state=$4 creds=$5 line exec="" kv w v words vals
    local -A env=([CREDENTIALS_DIRECTORY]=$creds)
    mkdir -p "$creds" "$state"
    EXEC=()
    while IFS= read -r line; do
        line=${line//%i/$inst}
        line=${line//%H/$(hostname)}
        line=${line//\/etc\/tessera\//$etc/}
        case $line in
        Environment=*)
            read -ra words <<<"${line#Environment=}"
            for kv in "${words[@]}"; do env[${kv%%=*}]=${kv#*=}; done
            ;;
        EnvironmentFile=*)
            if [ ! -f "${line#EnvironmentFile=}" ]; then
                WHY+="$(basename "$unit"): no EnvironmentFile ${line#EnvironmentFile=}; "
                return 1
            fi
            while IFS= read -r kv; do
                [[ $kv =~ ^([A-Za-z_][A-Za-z0-9_]*)=(.*)$ ]] && env[${BASH_REMATCH[1]}]=${BASH_REMATCH[2]}
            done <"${line#EnvironmentFile=}"
            ;;
        LoadCredential=*)
            kv=${line#LoadCredential=}
            if ! install -m 0400 "${kv#*:}" "$creds/${kv%%:*}" 2>>"$CD/creds.err"; then
                WHY+="$(basename "$unit"): no credential file ${kv#*:}; "
                return 1
            fi
            ;;
        StateDirectory=*)
            mkdir -p "$state/${line#StateDirectory=}"
            env[STATE_DIRECTORY]=$state/${line#StateDirectory=}
            ;;
        ExecStart=*) exec=${line#ExecStart=} ;;
        esac
    done < <(sed -e ':a' -e '/\\$/N; s/\\\n//; ta' "$unit")
    if [ -z "$exec" ] || [[ $exec == *[\"\'%]* ]]; then
        WHY+="$(basename "$unit"): an ExecStart= this test cannot expand: $exec; "
        return 1
    fi
    read -ra words <<<"$exec"
    for w in "${words[@]}"; do
        if [[ $w =~ ^\$([A-Za-z_][A-Za-z0-9_]*)$ ]]; then
            read -ra vals <<<"${env[${BASH_REMATCH[1]}]:-}"
            EXEC+=("${vals[@]}")
        else
            while [[ $w =~ \$\{([A-Za-z_][A-Za-z0-9_]*)\} ]]; do
                v=${env[${BASH_REMATCH[1]}]:-}
                w=${w/"${BASH_REMATCH[0]}"/"$v"}
            done
            EXEC+=("$w")
        fi
    done
}

case_units_run() {
    local etc=$CD/etc-tessera k=$CD/keys tess units
    install_units || return
    tess=$UNITS_BIN
    units=$UNITS_DIR
    # /etc/tessera as contrib/systemd/README.md lays it out
    mkdir -p "$etc" "$k"
    (cd "$k" && "$tess" keygen server && "$tess" keygen worker && "$tess" keygen alice) \
        >"$CD/keygen.out" 2>"$CD/keygen.err" || {
        WHY+="tessera keygen failed: $(oneline "$CD/keygen.err"); "
        return
    }
    cp "$k/server.key" "$etc/server.key"
    cp "$k/worker.pub" "$etc/workers.allow"
    echo "$(grep -v '^#' "$k/alice.pub") alice admin" >"$etc/submitters"
    cp "$k/worker.key" "$etc/worker.key"
    cp "$k/server.pub" "$etc/worker-farm.server.pub"
    sed "s|^TESSERA_BIND=.*|TESSERA_BIND=tcp://127.0.0.1:$PORT|" "$ROOT/contrib/systemd/serve.conf" >"$etc/serve.conf"
    sed "s|^TESSERA_CONNECT=.*|TESSERA_CONNECT=$EP|" "$ROOT/contrib/systemd/worker-farm.conf" >"$etc/worker-farm.conf"
    grep -q "^TESSERA_BIND=tcp://127.0.0.1:$PORT\$" "$etc/serve.conf" || WHY+="serve.conf has no TESSERA_BIND line; "
    grep -q "^TESSERA_CONNECT=$EP\$" "$etc/worker-farm.conf" || WHY+="worker-farm.conf has no TESSERA_CONNECT line; "
    unit_exec "$units/tessera-serve.service" "" "$etc" "$CD/var-lib" "$CD/creds-serve" || return
    printf '%s\n' "${EXEC[@]}" >"$CD/serve.argv"
    [ "${EXEC[0]}" = "$UNITS_EXEC" ] || WHY+="tessera-serve.service runs ${EXEC[0]}; "
    EXEC[0]=$tess
    start_proc serve "${EXEC[@]}"
    local spid=$SPID
    if ! wait_listen $((10 * SCALE)); then
        WHY+="the service (as the unit runs it) did not listen on $EP: $(oneline "$CD/serve.err"); "
        return
    fi
    unit_exec "$units/tessera-worker@.service" farm "$etc" "$CD/var-lib" "$CD/creds-worker" || return
    printf '%s\n' "${EXEC[@]}" >"$CD/worker.argv"
    [ "${EXEC[0]}" = "$UNITS_EXEC" ] || WHY+="tessera-worker@.service runs ${EXEC[0]}; "
    EXEC[0]=$tess
    start_proc w1 "${EXEC[@]}"
    local wpid=$SPID
    PROC_CWD=$ROOT start_proc submit "$tess" submit --wait -o "$CD/out" --to "$EP" \
        --key "$k/alice.key" --server-key "$k/server.pub" --timeout-ms $((5000 * SCALE)) \
        scenes/quick.xml
    local sub=$SPID deadline=$(($(now_ms) + T_JOB * 1000))
    # the job, unless the service or the worker gives up first
    while alive "$sub" && alive "$wpid" && alive "$spid" && [ "$(now_ms)" -lt "$deadline" ]; do
        sleep 0.05
    done
    if wait_pid "$sub" 1; then
        [ "$RC" = 0 ] || WHY+="submit --wait exit status $RC: $(oneline "$CD/submit.err"); "
    else
        WHY+="submit --wait did not end (worker: $(oneline "$CD/w1.err"); service: $(oneline "$CD/serve.err")); "
        kill_hard "$sub"
    fi
    "$BIN" render -q -o "$CD/ref" scenes/quick.xml >"$CD/render_ref.out" 2>"$CD/render_ref.err" ||
        WHY+="$BIN failed to render quick.xml; "
    check_same "$CD/out" "$CD/ref"
    local blobs
    blobs=$(find "$CD/var-lib/tessera-worker-farm" -name '*.blob' 2>/dev/null | wc -l)
    [ "$blobs" -ge 1 ] || WHY+="no .blob in the worker's state folder (--cache \$STATE_DIRECTORY); "
    [ -n "$(ls -A "$CD/var-lib/tessera" 2>/dev/null)" ] || WHY+="the service's state folder is empty; "
    stop_worker "$wpid"
    kill -TERM "$spid"
    if ! wait_pid "$spid" "$T_STOP"; then
        WHY+="the service did not exit within $T_STOP s of SIGTERM; "
        kill_hard "$spid"
    elif [ "$RC" != 0 ]; then
        WHY+="the service exited $RC on SIGTERM: $(oneline "$CD/serve.err"); "
    fi
    INFO="$NSAME of $NWANT images identical; $blobs blobs in the worker's cache"
}

run_case "1. make install DESTDIR PREFIX=/usr: files where they belong, modes, units name /usr/bin/tessera; the installed binary renders quick.xml identical; make uninstall removes all" case_install
run_case "2. man page: no groff warning; every command of tessera help has its section, every option of its --help is named there" case_man
run_case "3. systemd-analyze verify: both installed units and a worker instance, no error, no warning; an unknown setting is caught" case_verify
run_case "4. bash completion: bash -n; 'tessera s' -> serve submit; commands and options as --help and the man page give them; scene files and folders" case_completion
run_case "5. the units' ExecStart, expanded as systemd would with the example confs and LoadCredential keys: service and worker render a submitted job identical, exit 0 on SIGTERM" case_units_run
procs_summary

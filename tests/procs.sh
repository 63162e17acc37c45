# tests/procs.sh: what the end-to-end scripts that start processes share, sourced by
# them (tests/e2e_farm.sh, tests/e2e_faults.sh, tests/e2e_anim.sh) after they set PROCS_NAME (the prefix
# of their temporary folder and of their messages):
#   now_ms, since T0             wall clock in ms; seconds since T0, one decimal
#   TMP                          a fresh temporary folder, removed on exit (kept, and
#                                named, when TESSERA_TEST_KEEP is set)
#   start_proc NAME ARGS...      a tracked background process (sets SPID; PNAME[SPID])
#   alive PID, wait_pid PID S    running?; wait at most S seconds (sets RC)
#   kill_hard PID                SIGKILL and reap (sets RC)
#   stop_worker PID [SIG]        SIGTERM (or SIG): the worker must exit 0 within T_STOP
#                                seconds (sets STOP_S); stop_case_procs: that for every
#                                worker (names w*) still running, SIGKILL for the rest
#   pick_port                    PORT and EP: a free port on 127.0.0.1 below the
#                                ephemeral range; wait_listen S: until it is listened on
#   netns_make, netns_active_opens NS   a network namespace of the script's own (NS),
#                                and the TCP connections attempted in it
#   read_status FILE             ST_* from a coordinator's --status file;
#   wait_status FILE PID S COND  until COND (shell, over ST_*) holds, PID exits or S pass
#   oneline FILE [N], check_sanitizers DIR, check_worker_logs FILE...
#   start_worker NAME ARGS...    a worker ($BIN) on $EP, named NAME, at -v
#   check_same DIR REFDIR [NAME...]  DIR holds exactly NAME... (default: what REFDIR
#                                holds), each byte-identical to REFDIR's
#   run_case TITLE FUNCTION      one case in its own folder $CD on a fresh port (retried
#                                on another if its coordinator could not bind), then
#                                report; the cases run are those whose number is in
#                                $PROCS_CASES (all when it is empty)
#   report TITLE, procs_summary  one ok/FAIL line; the script's last lines and exit
# Failures are appended to WHY (the caller's per-case verdict).
# On exit every tracked process still running gets SIGTERM (and SIGCONT, in case it is
# frozen), then SIGKILL after 3 s.
: "${PROCS_NAME:?set PROCS_NAME before sourcing tests/procs.sh}"

now_ms() {
    if [ -n "${EPOCHREALTIME:-}" ]; then
        local t=${EPOCHREALTIME/[.,]/}
        echo $((t / 1000))
    else
        date +%s%3N
    fi
}
T_BEGIN=$(now_ms)

# seconds since $1 (ms), one decimal
since() {
    local d=$(($(now_ms) - $1))
    printf '%d.%d' $((d / 1000)) $(((d % 1000) / 100))
}

TMP=$(mktemp -d "${TMPDIR:-/tmp}/tessera_${PROCS_NAME#e2e_}.XXXXXX") || exit 1

# ---- processes ------------------------------------------------------------
# Every process is started by start_proc (a direct child of this shell: its PID is the
# program itself) and listed in PIDS until it is reaped.
PIDS=()
declare -A PNAME=()

is_our_child() {
    local pid=$1 st ppid
    [ -r "/proc/$pid/stat" ] || return 1
    IFS= read -r st <"/proc/$pid/stat" 2>/dev/null || return 1
    st=${st##*) } # drop "pid (comm) ": "state ppid ..."
    read -r _ ppid _ <<<"$st"
    [ "$ppid" = "$$" ]
}

forget_pid() {
    local p keep=()
    for p in "${PIDS[@]}"; do
        [ "$p" = "$1" ] || keep+=("$p")
    done
    PIDS=("${keep[@]}")
}

cleanup() {
    local p n alive
    trap - EXIT INT TERM
    for p in "${PIDS[@]}"; do
        if is_our_child "$p"; then
            kill -TERM "$p" 2>/dev/null
            kill -CONT "$p" 2>/dev/null # a frozen one could not act on it
        fi
    done
    for n in $(seq 1 30); do
        alive=0
        for p in "${PIDS[@]}"; do
            is_our_child "$p" && alive=1
        done
        [ "$alive" = 0 ] && break
        sleep 0.1
    done
    for p in "${PIDS[@]}"; do
        is_our_child "$p" && kill -KILL "$p" 2>/dev/null
    done
    wait 2>/dev/null
    for p in "${NETNS[@]}"; do
        ip netns del "$p" 2>/dev/null
    done
    if [ -n "${TESSERA_TEST_KEEP:-}" ]; then
        echo "$PROCS_NAME: logs and images kept in $TMP"
    else
        rm -rf "$TMP"
    fi
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# start_proc NAME ARGS...: runs ARGS in the background, stdout and stderr to $CD/NAME.out
# and $CD/NAME.err, in the folder $PROC_CWD if set; sets SPID.
PROC_CWD=""
start_proc() {
    local name=$1
    shift
    (
        if [ -n "$PROC_CWD" ]; then cd "$PROC_CWD" || exit 99; fi
        ulimit -c 0
        exec "$@"
    ) >"$CD/$name.out" 2>"$CD/$name.err" </dev/null &
    SPID=$!
    PIDS+=("$SPID")
    PNAME[$SPID]=$name
}

alive() {
    kill -0 "$1" 2>/dev/null && [ "$(cut -d' ' -f3 "/proc/$1/stat" 2>/dev/null)" != Z ]
}

# wait_pid PID SECONDS: waits for PID to exit, at most SECONDS; sets RC to its exit
# status, or to "timeout" (the process is left running).
wait_pid() {
    local pid=$1 deadline=$(($(now_ms) + $2 * 1000))
    while alive "$pid"; do
        if [ "$(now_ms)" -ge "$deadline" ]; then
            RC=timeout
            return 1
        fi
        sleep 0.02
    done
    wait "$pid" 2>/dev/null # a signal shows in RC; no "Killed" notice
    RC=$?
    forget_pid "$pid"
    return 0
}

# kill_hard PID: SIGKILL and reap at once; sets RC.
kill_hard() {
    kill -KILL "$1" 2>/dev/null
    wait "$1" 2>/dev/null
    RC=$?
    forget_pid "$1"
}

# stop_worker PID [SIGNAL]: SIGTERM by default (then SIGCONT, should it be frozen); the
# worker must exit 0 within T_STOP seconds. Sets STOP_S to the seconds it took.
stop_worker() {
    local pid=$1 sig=${2:-TERM} name=${PNAME[$1]:-?} t0
    t0=$(now_ms)
    if ! alive "$pid"; then
        wait "$pid"
        WHY+="worker $name had already exited (status $?) before SIG$sig; "
        forget_pid "$pid"
        return
    fi
    kill "-$sig" "$pid"
    kill -CONT "$pid" 2>/dev/null
    if ! wait_pid "$pid" "$T_STOP"; then
        WHY+="worker $name did not exit within ${T_STOP} s of SIG$sig; "
        kill_hard "$pid"
    elif [ "$RC" -ne 0 ]; then
        WHY+="worker $name exited $RC on SIG$sig, expected 0; "
    fi
    STOP_S=$(since "$t0")
}

# Stops whatever the case left running: workers (names w*) by stop_worker, anything
# else by SIGKILL, which is a failure.
stop_case_procs() {
    local p
    for p in "${PIDS[@]}"; do
        case "${PNAME[$p]:-}" in
        w*) stop_worker "$p" ;;
        *)
            WHY+="${PNAME[$p]:-process $p} still running at the end of the case; "
            kill_hard "$p"
            ;;
        esac
    done
}

# ---- ports ----------------------------------------------------------------
# A port below the ephemeral range (a worker's connect attempts to a port in that range
# can, rarely, connect the socket to itself) where nothing listens.
read -r EPH_LO _ </proc/sys/net/ipv4/ip_local_port_range 2>/dev/null || EPH_LO=32768
PORT_LO=20000
PORT_SPAN=$((EPH_LO - PORT_LO))
[ "$PORT_SPAN" -ge 1000 ] || PORT_SPAN=20000
port_listened() {
    if command -v ss >/dev/null 2>&1; then
        [ -n "$(ss -Htln "sport = :$1" 2>/dev/null)" ]
    else
        (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
    fi
}
pick_port() {
    local _i p
    for _i in $(seq 1 50); do
        p=$((PORT_LO + RANDOM % PORT_SPAN))
        port_listened "$p" || break
    done
    PORT=$p
    EP="tcp://127.0.0.1:$PORT"
}

# wait_listen SECONDS: waits until something listens on $PORT (a coordinator that has
# bound it), at most SECONDS; fails if nothing did.
wait_listen() {
    local deadline=$(($(now_ms) + $1 * 1000))
    until port_listened "$PORT"; do
        [ "$(now_ms)" -lt "$deadline" ] || return 1
        sleep 0.02
    done
}

# ---- network namespaces ---------------------------------------------------
# netns_make: NS, a network namespace of this script's own (loopback up), removed on
# exit; fails (quietly) where they cannot be made (not root, no iproute2). Counters
# such as /proc/net/snmp's are the namespace's own: what runs in it is all they count.
NETNS=()
netns_make() {
    NS="tessera-test-$$-${#NETNS[@]}"
    command -v ip >/dev/null 2>&1 || return 1
    ip netns add "$NS" 2>/dev/null || return 1
    NETNS+=("$NS")
    ip netns exec "$NS" ip link set lo up 2>/dev/null
}

# netns_active_opens NS: TCP connections attempted in NS so far (ActiveOpens).
netns_active_opens() {
    ip netns exec "$1" awk '$1 == "Tcp:" { if (!n) { for (i = 2; i <= NF; i++) if ($i == "ActiveOpens") n = i }
                                          else { print $n; exit } }' /proc/net/snmp
}

# ---- checks ---------------------------------------------------------------
oneline() {
    head -c "${2:-300}" "$1" 2>/dev/null | tr '\n' '|'
}

# coord_finish PID LOG WANT SECONDS: waits for a coordinator (its stderr in
# $CD/LOG.err) and checks its exit status; a failed bind sets BIND_FAILED (the
# case is retried on another port).
coord_finish() {
    local pid=$1 log=$2 want=$3 secs=$4
    if ! wait_pid "$pid" "$secs"; then
        WHY+="coordinator $log did not finish within $secs s (stderr: $(oneline "$CD/$log.err")); "
        kill_hard "$pid"
        return 1
    fi
    if [ "$RC" -eq 2 ] && grep -q 'cannot bind' "$CD/$log.err"; then
        BIND_FAILED=1
        return 1
    fi
    if [ "$RC" -gt 128 ]; then
        WHY+="coordinator $log killed by signal $((RC - 128)); "
    elif [ "$RC" -ne "$want" ]; then
        WHY+="coordinator $log exit status $RC, expected $want (stderr: $(oneline "$CD/$log.err")); "
    fi
    [ "$RC" -eq "$want" ]
}

# A sanitizer report on the stderr of any process of the case.
check_sanitizers() {
    local f
    for f in "$1"/*.err; do
        [ -f "$f" ] || continue
        if grep -Eq 'ERROR: AddressSanitizer|runtime error:|LeakSanitizer|ThreadSanitizer|ERROR: .*Sanitizer' "$f"; then
            WHY+="sanitizer report in $(basename "$f"): $(grep -Em1 'Sanitizer|runtime error:' "$f"); "
        fi
    done
}

# Honest workers' logs (-v) hold only session events: anything dropped, failed,
# malformed or ignored is a fault. check_worker_logs FILE...
check_worker_logs() {
    local f
    for f in "$@"; do
        [ -f "$f" ] || continue
        if grep -Eiq 'dropped|failed|malformed|ignored|violation|error|refused' "$f"; then
            WHY+="$(basename "$f" .err) logged: $(grep -Eim1 'dropped|failed|malformed|ignored|violation|error|refused' "$f"); "
        fi
    done
}

# read_status FILE: sets ST_DONE ST_TOTAL ST_IMAGES_DONE ST_IMAGES_TOTAL ST_WORKERS
# ST_FINISHED ST_STOPPED from the coordinator's one-line JSON status (--status); fails if it
# is absent or unreadable.
read_status() {
    local s=""
    [ -f "$1" ] || return 1
    IFS= read -r s <"$1" 2>/dev/null || [ -n "$s" ] || return 1
    [[ $s =~ \"tiles_done\":\ *([0-9]+) ]] || return 1
    ST_DONE=${BASH_REMATCH[1]}
    [[ $s =~ \"tiles_total\":\ *([0-9]+) ]] || return 1
    ST_TOTAL=${BASH_REMATCH[1]}
    [[ $s =~ \"images_done\":\ *([0-9]+) ]] || return 1
    ST_IMAGES_DONE=${BASH_REMATCH[1]}
    [[ $s =~ \"images_total\":\ *([0-9]+) ]] || return 1
    ST_IMAGES_TOTAL=${BASH_REMATCH[1]}
    [[ $s =~ \"workers\":\ *([0-9]+) ]] || return 1
    ST_WORKERS=${BASH_REMATCH[1]}
    [[ $s =~ \"finished\":\ *(true|false) ]] || return 1
    ST_FINISHED=${BASH_REMATCH[1]}
    ST_STOPPED=false
    [[ $s =~ \"stopped\":\ *(true|false) ]] && ST_STOPPED=${BASH_REMATCH[1]}
}

# wait_status FILE PID SECONDS CONDITION: polls until CONDITION (a shell
# expression over ST_*) holds, PID exits or SECONDS pass; fails unless it held.
wait_status() {
    local f=$1 pid=$2 deadline=$(($(now_ms) + $3 * 1000)) cond=$4
    while alive "$pid" && [ "$(now_ms)" -lt "$deadline" ]; do
        if read_status "$f" && eval "$cond"; then
            return 0
        fi
        sleep 0.05
    done
    read_status "$f" && eval "$cond"
}

# read_farm FILE: the "farm" object of a --stats file into FS[key].
declare -A FS=()
read_farm() {
    local line kv
    FS=()
    if ! line=$(python3 -c '
import json, sys
f = json.load(open(sys.argv[1]))["farm"]
print(" ".join("%s=%d" % (k, int(v)) for k, v in f.items()))' "$1" 2>&1); then
        WHY+="no readable --stats in $(basename "$1"): $(printf '%s' "$line" | tail -1); "
        return 1
    fi
    for kv in $line; do
        FS[${kv%%=*}]=${kv#*=}
    done
}

# fs KEY: a figure of the last read_farm, -1 if absent.
fs() {
    echo "${FS[$1]:--1}"
}

# farm_is WHAT OP VALUE: appends to WHY unless figure WHAT OP VALUE (-eq, -ge, ...).
farm_is() {
    local v
    v=$(fs "$1")
    test "$v" "$2" "$3" || WHY+="stats: $1 is $v, expected $2 $3; "
}

# start_worker NAME ARGS...: a worker on $EP at -v with extra ARGS; sets SPID.
start_worker() {
    local name=$1
    shift
    start_proc "$name" "$BIN" worker --connect "$EP" --name "$name" -v "$@"
}

# check_same DIR REFDIR [NAME...]: every NAME (default: every file of REFDIR) in DIR is
# byte-identical to REFDIR/NAME, and DIR holds nothing else (no journal, no temporary,
# no stray file). Sets NSAME and NWANT; at most three differences are spelled out.
check_same() {
    local dir=$1 ref=$2 f extra nbad=0
    shift 2
    local names=("$@")
    if [ "${#names[@]}" = 0 ]; then
        mapfile -t names < <(ls -A "$ref")
    fi
    NSAME=0
    NWANT=${#names[@]}
    for f in "${names[@]}"; do
        if [ -f "$dir/$f" ] && cmp -s "$ref/$f" "$dir/$f"; then
            NSAME=$((NSAME + 1))
            continue
        fi
        nbad=$((nbad + 1))
        if [ "$nbad" -le 3 ]; then
            if [ -f "$dir/$f" ]; then WHY+="$f differs from render; "; else WHY+="$f missing; "; fi
        fi
    done
    [ "$nbad" -le 3 ] || WHY+="($nbad of $NWANT images missing or different); "
    # shellcheck disable=SC2010  # names here are ours, plain ASCII
    extra=$(ls -A "$dir" 2>/dev/null | grep -vxF "$(printf '%s\n' "${names[@]}")" | head -3 | tr '\n' ' ')
    [ -z "$extra" ] || WHY+="unexpected files in $(basename "$dir"): $extra; "
}

# ---- cases ----------------------------------------------------------------
npass=0
nfail=0
failed=()
TIMES=()
FIGURES=()

report() {
    if [ -z "$WHY" ]; then
        npass=$((npass + 1))
        printf 'ok   %s\n' "$1"
    else
        nfail=$((nfail + 1))
        failed+=("$1")
        printf 'FAIL %s: %s\n' "$1" "${WHY%; }"
    fi
}

# run_case TITLE FUNCTION: runs FUNCTION (which fills WHY and may set INFO) in its own
# folder $CD with a fresh port; retried on another port (at most three times) if its
# coordinator could not bind. TITLE starts with the case's number and a dot.
CASE_N=0
run_case() {
    local title=$1 fn=$2 attempt t0 n=${1%%.*}
    if [ -n "${PROCS_CASES:-}" ] && [[ " $PROCS_CASES " != *" $n "* ]]; then
        return
    fi
    for attempt in 1 2 3; do
        CASE_N=$((CASE_N + 1))
        CD="$TMP/case$CASE_N"
        mkdir -p "$CD"
        WHY=""
        INFO=""
        BIND_FAILED=0
        pick_port
        t0=$(now_ms)
        "$fn"
        stop_case_procs
        check_sanitizers "$CD"
        if [ "$BIND_FAILED" = 1 ] && [ "$attempt" -lt 3 ]; then
            echo "note: $title: cannot bind port $PORT, retrying on another"
            continue
        fi
        [ "$BIND_FAILED" = 1 ] && WHY+="could not bind a port in three attempts; "
        break
    done
    local secs
    secs=$(since "$t0")
    TIMES+=("$n=${secs}s")
    [ -z "$INFO" ] || FIGURES+=("$n. $INFO")
    report "$title [$secs s${INFO:+; $INFO}]"
}

# procs_summary: the wall times and figures of the cases, the verdict line, and the exit
# status (1 if any case failed).
procs_summary() {
    local f
    echo "wall times: ${TIMES[*]}"
    for f in "${FIGURES[@]}"; do
        echo "figures $f"
    done
    echo "$PROCS_NAME: $npass passed, $nfail failed, $(since "$T_BEGIN") s in all ($BIN)"
    if [ "$nfail" -ne 0 ]; then
        printf '  failed: %s\n' "${failed[@]}"
        exit 1
    fi
    exit 0
}

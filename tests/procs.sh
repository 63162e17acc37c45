# tests/procs.sh: what the end-to-end scripts that start processes share, sourced by
# them (tests/e2e_farm.sh, tests/e2e_faults.sh) after they set PROCS_NAME (the prefix
# of their temporary folder and of their messages):
#   now_ms, since T0             wall clock in ms; seconds since T0, one decimal
#   TMP                          a fresh temporary folder, removed on exit (kept, and
#                                named, when TESSERA_TEST_KEEP is set)
#   start_proc NAME ARGS...      a tracked background process (sets SPID; PNAME[SPID])
#   alive PID, wait_pid PID S    running?; wait at most S seconds (sets RC)
#   kill_hard PID                SIGKILL and reap (sets RC)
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

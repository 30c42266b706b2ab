# Shared by scripts/position_loop.sh and scripts/teleop_pair.sh (source it, bash).
# Starts nodes as separate processes, stops them cleanly, prints the run summary.
#
# Variables the caller sets: repo, bag, logdir, clock, domain_id, from_source and
# respawn (1: restart a node other than the plants and the recorder that exits
# during the run, with the same command line, after 0.5 s, at most 5 times).

graph_pids=()
graph_names=()
graph_exes=()      # how each node is started (graph_exe), word-split on use
graph_nss=()       # its namespace
graph_args=()      # its ROS arguments, shell-quoted (printf %q)
graph_respawns=()  # how often it was started again
graph_respawn_max=5
graph_respawn_delay=0.5

# Resolve the run's bag directory (default runs/PREFIX_<date>), refuse an existing one,
# make its .logs directory (sets the globals bag and logdir) and export the DDS
# settings of the run (ROS_DOMAIN_ID from --domain-id, localhost discovery).
graph_prepare_run() {
    local prog="$1" prefix="$2"
    [ -n "$bag" ] || bag="runs/${prefix}_$(date +%Y%m%d_%H%M%S)"
    if [ -e "$bag" ]; then echo "$prog: $bag exists" >&2; exit 2; fi
    mkdir -p "$(dirname "$bag")"
    bag="$(cd "$(dirname "$bag")" && pwd)/$(basename "$bag")"
    logdir="$bag.logs"
    mkdir -p "$logdir"
    if [ -n "$domain_id" ]; then export ROS_DOMAIN_ID="$domain_id"; fi
    export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
}

# Pick how to start an executable: `ros2 run` if a ros2 CLI is on PATH, else the
# venv's lib/pneumatic_pwm_ctrl/NAME (where ros2 run would look), else PATH.
# --from-source runs the modules of this checkout (python -m, PYTHONPATH=repo).
graph_exe() {
    local name="$1"
    if [ "${from_source:-0}" = 1 ]; then
        echo "env PYTHONPATH=$repo${PYTHONPATH:+:$PYTHONPATH} python -m pneumatic_pwm_ctrl.nodes.$name"
    elif command -v ros2 >/dev/null 2>&1; then
        echo "ros2 run pneumatic_pwm_ctrl $name"
    elif [ -n "${VIRTUAL_ENV:-}" ] && [ -x "$VIRTUAL_ENV/lib/pneumatic_pwm_ctrl/$name" ]; then
        echo "$VIRTUAL_ENV/lib/pneumatic_pwm_ctrl/$name"
    elif [ -x "$repo/.venv/lib/pneumatic_pwm_ctrl/$name" ]; then
        echo "$repo/.venv/lib/pneumatic_pwm_ctrl/$name"
    elif command -v "$name" >/dev/null 2>&1; then
        command -v "$name"
    else
        echo "graph: cannot find the executable $name (run scripts/setup_env.sh)" >&2
        return 1
    fi
}

# graph_start LABEL EXECUTABLE NAMESPACE [ROS ARGS...]: start one node in the background
# (log $logdir/LABEL.log); remembers the command line for graph_respawn.
graph_start() {
    local label="$1" name="$2" ns="$3"
    shift 3
    local exe
    exe="$(graph_exe "$name")" || exit 1
    : >"$logdir/$label.log"
    graph_exes+=("$exe")
    graph_nss+=("$ns")
    graph_args+=("$(printf '%q ' "$@")")
    graph_names+=("$label")
    graph_respawns+=(0)
    graph_launch "${#graph_pids[@]}"
}

# graph_launch INDEX: start node INDEX with its remembered command line, log appended
# (sets graph_pids[INDEX]).
graph_launch() {
    local i="$1"
    local -a args
    eval "args=(${graph_args[$i]})"
    # shellcheck disable=SC2086
    ${graph_exes[$i]} --ros-args -r "__ns:=${graph_nss[$i]}" "${args[@]}" \
        >>"$logdir/${graph_names[$i]}.log" 2>&1 &
    graph_pids[i]="$!"
}

# graph_respawn INDEX: reap node INDEX, start it again after graph_respawn_delay s
# unless it was already restarted graph_respawn_max times (then return 1).
graph_respawn() {
    local i="$1" status=0 n
    wait "${graph_pids[$i]}" 2>/dev/null || status=$?
    n=$((graph_respawns[i] + 1))
    if [ "$n" -gt "$graph_respawn_max" ]; then
        echo "[graph] ${graph_names[$i]} exited (status $status) after $graph_respawn_max respawns" >&2
        return 1
    fi
    echo "[graph] ${graph_names[$i]} exited (status $status): respawning" >&2
    sleep "$graph_respawn_delay"
    graph_respawns[i]="$n"
    echo "--- [graph] respawned ${graph_names[$i]} ($n) ---" >>"$logdir/${graph_names[$i]}.log"
    graph_launch "$i"
    echo "[graph] respawned ${graph_names[$i]} ($n)" >&2
}

# graph_stop [PID...]: SIGTERM the given (default: all) nodes still running, wait for them.
graph_stop() {
    local pids=("$@") pid
    [ "${#pids[@]}" -gt 0 ] || pids=("${graph_pids[@]}")
    for pid in "${pids[@]}"; do
        kill -TERM "$pid" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        if ! graph_wait_pid "$pid" 10; then
            echo "[graph] $(graph_label "$pid") did not stop within 10 s: SIGKILL" >&2
            kill -KILL "$pid" 2>/dev/null || true
            wait "$pid" 2>/dev/null || true   # reaped before the script goes on or exits
        fi
    done
}

# graph_label PID: the label of a node's pid (the pid itself if unknown).
graph_label() {
    local i
    for i in "${!graph_pids[@]}"; do
        if [ "${graph_pids[$i]}" = "$1" ]; then echo "${graph_names[$i]}"; return; fi
    done
    echo "$1"
}

# graph_wait_pid PID SECONDS: wait for a child to exit (0) or time out (1).
graph_wait_pid() {
    local pid="$1" limit="$2" waited=0
    while kill -0 "$pid" 2>/dev/null; do
        if [ "$waited" -ge $((limit * 10)) ]; then
            return 1
        fi
        sleep 0.1
        waited=$((waited + 1))
    done
    wait "$pid" 2>/dev/null || true
    return 0
}

# On SIGINT/SIGTERM: stop every node, print what was recorded, exit 130 (also when
# the summary cannot be computed from what was recorded).
graph_interrupted() {
    echo "[graph] stopping every node" >&2
    graph_stop
    graph_summary || echo "[graph] no summary of the bag $bag" >&2
    exit 130
}

graph_summary() {
    if [ -f "$bag/metadata.yaml" ]; then
        local py=(python)
        if [ "${from_source:-0}" = 1 ]; then
            PYTHONPATH="$repo${PYTHONPATH:+:$PYTHONPATH}" python -m pneumatic_pwm_ctrl.nodes.summary "$bag"
        else
            "${py[@]}" -m pneumatic_pwm_ctrl.nodes.summary "$bag"
        fi
    else
        echo "[graph] no bag at $bag (see the logs in $logdir)" >&2
        return 1
    fi
}

# graph_finish RECORDER_PID PLANT_PID...: wait for the plants (they stop after the
# duration), then for the recorder to close its bag (idle_exit), then stop the rest.
# Any other node exiting first aborts the run (with respawn=1: is started again, at
# most graph_respawn_max times; never the recorder); so does a plant still running
# graph_plant_grace s after another plant ended (it waits for a peer that is gone).
graph_finish() {
    local recorder_pid="$1"
    shift
    local plants=("$@") pid i alive ended first_end=-1 now grace
    grace="${graph_plant_grace:-5}"
    [ "${clock:-lockstep}" = lockstep ] || grace="${graph_plant_grace:-15}"
    while :; do
        alive=0
        ended=0
        for pid in "${plants[@]}"; do
            if kill -0 "$pid" 2>/dev/null; then alive=1; else ended=1; fi
        done
        [ "$alive" = 0 ] && break
        if [ "$ended" = 1 ]; then
            now="$SECONDS"
            [ "$first_end" -ge 0 ] || first_end="$now"
            if [ $((now - first_end)) -ge "$grace" ]; then
                echo "[graph] a plant ended, another one still runs after ${grace} s: stopping the run" >&2
                graph_stop
                return 1
            fi
        fi
        for i in "${!graph_pids[@]}"; do
            pid="${graph_pids[$i]}"
            case " ${plants[*]} " in *" $pid "*) continue ;; esac
            if ! kill -0 "$pid" 2>/dev/null; then
                if [ "${respawn:-0}" = 1 ] && [ "$pid" != "$recorder_pid" ] &&
                        graph_respawn "$i"; then
                    continue
                fi
                echo "[graph] ${graph_names[$i]} exited early: see $logdir/${graph_names[$i]}.log" >&2
                tail -n 5 "$logdir/${graph_names[$i]}.log" >&2 || true
                graph_stop
                return 1
            fi
        done
        sleep 0.2
    done
    for pid in "${plants[@]}"; do
        wait "$pid" || echo "[graph] a plant exited with status $? (see $logdir)" >&2
    done
    if ! graph_wait_pid "$recorder_pid" 60; then
        echo "[graph] the recorder did not close within 60 s: stopping it" >&2
        graph_stop "$recorder_pid"
    fi
    graph_stop
}

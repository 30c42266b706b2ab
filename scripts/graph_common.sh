# Shared by scripts/position_loop.sh and scripts/teleop_pair.sh (source it, bash).
# Starts nodes as separate processes, stops them cleanly, prints the run summary.
#
# Variables the caller sets: repo, bag, logdir, clock, domain_id, from_source.

graph_pids=()
graph_names=()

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

# graph_start LABEL EXECUTABLE NAMESPACE [ROS ARGS...]: start one node in the background.
graph_start() {
    local label="$1" name="$2" ns="$3"
    shift 3
    local exe
    exe="$(graph_exe "$name")" || exit 1
    # shellcheck disable=SC2086
    $exe --ros-args -r "__ns:=$ns" "$@" >"$logdir/$label.log" 2>&1 &
    graph_pids+=("$!")
    graph_names+=("$label")
}

# graph_stop [PID...]: SIGTERM the given (default: all) nodes still running, wait for them.
graph_stop() {
    local pids=("$@") pid
    [ "${#pids[@]}" -gt 0 ] || pids=("${graph_pids[@]}")
    for pid in "${pids[@]}"; do
        kill -TERM "$pid" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        graph_wait_pid "$pid" 10 || kill -KILL "$pid" 2>/dev/null || true
    done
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

graph_interrupted() {
    echo "[graph] stopping every node" >&2
    graph_stop
    graph_summary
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
# duration; any other node exiting first aborts the run), then for the recorder to
# close its bag (idle_exit), then stop the rest.
graph_finish() {
    local recorder_pid="$1"
    shift
    local plants=("$@") pid i alive
    while :; do
        alive=0
        for pid in "${plants[@]}"; do
            kill -0 "$pid" 2>/dev/null && alive=1
        done
        [ "$alive" = 0 ] && break
        for i in "${!graph_pids[@]}"; do
            pid="${graph_pids[$i]}"
            case " ${plants[*]} " in *" $pid "*) continue ;; esac
            if ! kill -0 "$pid" 2>/dev/null; then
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

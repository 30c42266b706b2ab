#!/usr/bin/env bash
# The force-position teleoperation pair (E7) as a ROS graph, one process per node:
#   /master: plant_sim (clock owner), force_controller, pwm_scheduler, operator_sim
#   /slave:  plant_sim (soft wall), position_controller, pwm_scheduler
#   /teleop_coordinator, /bag_recorder
# Records a bag, stops every process after the run (or on Ctrl-C), prints the metrics.
#
# usage: scripts/teleop_pair.sh [--modes 3|7] [--clock lockstep|realtime] [--duration S]
#            [--bag DIR] [--domain-id N] [--params FILE] [--seed N] [--respawn]
#            [--from-source]
#   --duration: simulated s in lockstep, wall s in realtime (default 20).
#   --params: ROS parameter YAML (default config/teleop_pair.yaml).
#   --seed N: master plant seed N, slave N + 1 (as the offline runner).
#   --respawn: start a node that exits during the run (not a plant, not the recorder)
#     again with the same command line after 0.5 s, at most 5 times per node (as
#     launch's respawn=True); without it any node exiting early stops the run.
#   --from-source: run this checkout's modules instead of the installed executables.
# Assumes scripts/setup_env.sh has run (it sources scripts/env.sh).
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
modes=7
clock=lockstep
duration=20
bag=""
domain_id="${ROS_DOMAIN_ID:-}"
params="$repo/config/teleop_pair.yaml"
seed=0
from_source=0
respawn=0

usage() { sed -n '2,18p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
    case "$1" in
        --modes) modes="$2"; shift 2 ;;
        --clock) clock="$2"; shift 2 ;;
        --duration) duration="$2"; shift 2 ;;
        --bag) bag="$2"; shift 2 ;;
        --domain-id) domain_id="$2"; shift 2 ;;
        --params) params="$2"; shift 2 ;;
        --seed) seed="$2"; shift 2 ;;
        --from-source) from_source=1; shift ;;
        --respawn) respawn=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "teleop_pair.sh: unknown argument $1" >&2; usage >&2; exit 2 ;;
    esac
done
case "$modes" in 3|7) ;; *) echo "teleop_pair.sh: --modes 3|7" >&2; exit 2 ;; esac
case "$clock" in lockstep|realtime) ;; *)
    echo "teleop_pair.sh: --clock lockstep|realtime" >&2; exit 2 ;; esac
[ -f "$params" ] || { echo "teleop_pair.sh: no params file $params" >&2; exit 2; }
case "$duration" in *.*|*e*|*E*) ;; *) duration="$duration.0" ;; esac

set +u
# shellcheck disable=SC1091
. "$repo/scripts/env.sh"
set -u
# shellcheck source=scripts/graph_common.sh
. "$repo/scripts/graph_common.sh"

graph_prepare_run teleop_pair.sh teleop

sim_time=false
[ "$clock" = lockstep ] && sim_time=true
common=(--params-file "$params" -p "clock_mode:=$clock" -p "use_sim_time:=$sim_time"
        -p scenario:=E7)
plant=(-p "duration:=$duration")

trap graph_interrupted INT TERM
echo "[teleop_pair] E7, $modes modes, $clock, ${duration} s, bag $bag, ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}"
graph_start bag_recorder bag_recorder / "${common[@]}" -p "bag_path:=$bag" \
    -p namespaces:=/master,/slave -p idle_exit:=3.0 \
    -p "wait_for_nodes:=/teleop_coordinator,/master/force_controller,/master/pwm_scheduler,/master/operator_sim,/slave/position_controller,/slave/pwm_scheduler,/slave/plant_sim,/master/plant_sim"
recorder_pid="${graph_pids[-1]}"
graph_start teleop_coordinator teleop_coordinator / "${common[@]}"
graph_start master_force_controller force_controller /master "${common[@]}" -p "modes:=$modes"
graph_start master_pwm_scheduler pwm_scheduler /master "${common[@]}" -p mode_per_sample:=true
graph_start operator_sim operator_sim /master "${common[@]}" -p "duration:=$duration"
graph_start slave_position_controller position_controller /slave "${common[@]}" \
    -p "law:=MBC$modes"
graph_start slave_pwm_scheduler pwm_scheduler /slave "${common[@]}"
graph_start slave_plant_sim plant_sim /slave "${common[@]}" "${plant[@]}" \
    -p plant_group:=slave_plant -p "seed:=$((seed + 1))" -p wait_for_recorder:=/bag_recorder
slave_pid="${graph_pids[-1]}"
graph_start master_plant_sim plant_sim /master "${common[@]}" "${plant[@]}" \
    -p plant_group:=master_plant -p "seed:=$seed" -p clock_owner:=true \
    -p wait_for_external_force:=true -p lockstep_peers:=/slave -p wait_for_recorder:=/bag_recorder \
    -p "wait_for_nodes:=/bag_recorder,/teleop_coordinator,/master/force_controller,/master/pwm_scheduler,/master/operator_sim,/slave/position_controller,/slave/pwm_scheduler,/slave/plant_sim"
master_pid="${graph_pids[-1]}"

graph_finish "$recorder_pid" "$master_pid" "$slave_pid" || { trap - INT TERM; exit 1; }
trap - INT TERM
graph_summary

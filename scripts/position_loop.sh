#!/usr/bin/env bash
# The single position loop as a ROS graph, one process per node, in /actuator:
#   plant_sim -> reference_generator -> position_controller -> pwm_scheduler -> plant_sim
# plus bag_recorder. Records a bag, stops every process after the run (or on
# Ctrl-C) and prints the run's metrics.
#
# usage: scripts/position_loop.sh [--scenario NAME|FILE] [--controller MBC3|MBC5|MBC7|MBC9|SC3|SC7]
#            [--clock lockstep|realtime] [--duration S] [--bag DIR] [--domain-id N]
#            [--params FILE] [--seed N] [--respawn] [--from-source]
#   --duration: simulated s in lockstep, wall s in realtime; default the scenario's.
#   --params: ROS parameter YAML (default config/position_loop.yaml).
#   --respawn: start a node that exits during the run (not a plant, not the recorder)
#     again with the same command line after 0.5 s, at most 5 times per node (as
#     launch's respawn=True); without it any node exiting early stops the run.
#   --from-source: run this checkout's modules instead of the installed executables.
# Assumes scripts/setup_env.sh has run (it sources scripts/env.sh).
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
scenario=E1
controller=MBC7
clock=lockstep
duration=0
bag=""
domain_id="${ROS_DOMAIN_ID:-}"
params="$repo/config/position_loop.yaml"
seed=0
from_source=0
respawn=0

usage() { sed -n '2,16p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
    case "$1" in
        --scenario) scenario="$2"; shift 2 ;;
        --controller) controller="$(echo "$2" | tr '[:lower:]' '[:upper:]')"; shift 2 ;;
        --clock) clock="$2"; shift 2 ;;
        --duration) duration="$2"; shift 2 ;;
        --bag) bag="$2"; shift 2 ;;
        --domain-id) domain_id="$2"; shift 2 ;;
        --params) params="$2"; shift 2 ;;
        --seed) seed="$2"; shift 2 ;;
        --from-source) from_source=1; shift ;;
        --respawn) respawn=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "position_loop.sh: unknown argument $1" >&2; usage >&2; exit 2 ;;
    esac
done
case "$controller" in MBC3|MBC5|MBC7|MBC9|SC3|SC7) ;; *)
    echo "position_loop.sh: --controller MBC3|MBC5|MBC7|MBC9|SC3|SC7" >&2; exit 2 ;; esac
case "$clock" in lockstep|realtime) ;; *)
    echo "position_loop.sh: --clock lockstep|realtime" >&2; exit 2 ;; esac
[ -f "$params" ] || { echo "position_loop.sh: no params file $params" >&2; exit 2; }
if [ -f "$scenario" ]; then scenario="$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")"; fi

set +u
# shellcheck disable=SC1091
. "$repo/scripts/env.sh"
set -u
# shellcheck source=scripts/graph_common.sh
. "$repo/scripts/graph_common.sh"

graph_prepare_run position_loop.sh position

case "$duration" in *.*|*e*|*E*) ;; *) duration="$duration.0" ;; esac
sim_time=false
[ "$clock" = lockstep ] && sim_time=true
mode_per_sample=false
case "$controller" in SC*) mode_per_sample=true ;; esac
common=(--params-file "$params" -p "clock_mode:=$clock" -p "use_sim_time:=$sim_time"
        -p "scenario:=$scenario")
ns=/actuator

trap graph_interrupted INT TERM
echo "[position_loop] $scenario $controller, $clock, bag $bag, ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}"
graph_start bag_recorder bag_recorder / "${common[@]}" -p "bag_path:=$bag" \
    -p "namespaces:=$ns" -p idle_exit:=3.0 \
    -p "wait_for_nodes:=$ns/reference_generator,$ns/position_controller,$ns/pwm_scheduler,$ns/plant_sim"
recorder_pid="${graph_pids[-1]}"
graph_start reference_generator reference_generator "$ns" "${common[@]}"
graph_start position_controller position_controller "$ns" "${common[@]}" -p "law:=$controller"
graph_start pwm_scheduler pwm_scheduler "$ns" "${common[@]}" \
    -p "mode_per_sample:=$mode_per_sample"
graph_start plant_sim plant_sim "$ns" "${common[@]}" -p clock_owner:=true -p "seed:=$seed" \
    -p "duration:=$duration" -p wait_for_recorder:=/bag_recorder \
    -p "wait_for_nodes:=/bag_recorder,$ns/reference_generator,$ns/position_controller,$ns/pwm_scheduler"
plant_pid="${graph_pids[-1]}"

graph_finish "$recorder_pid" "$plant_pid" || { trap - INT TERM; exit 1; }
trap - INT TERM
graph_summary

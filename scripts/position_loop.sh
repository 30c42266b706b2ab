#!/usr/bin/env bash
# The single position loop as a ROS 2 graph, in /actuator:
#   plant_sim -> reference_generator -> position_controller -> pwm_scheduler -> plant_sim
# plus bag_recorder. Records a bag, stops every process after the run (or on Ctrl-C /
# SIGTERM) and prints the run's metrics. The wiring is core/loop/wiring.py's position_loop;
# this runs `pneumatic_graph loop` (pneumatic_pwm_ctrl/launcher).
#
# usage: scripts/position_loop.sh [--scenario NAME|FILE]
#            [--controller MBC3|MBC5|MBC7|MBC9|SC3|SC7|EXCITE]
#            [--clock lockstep|realtime] [--duration S] [--bag DIR] [--domain-id N]
#            [--params FILE] [--seed N] [--respawn] [--composition node|actuator|single]
#            [--rt-priority N] [--cpus LIST] [--mlock] [--print] [--from-source]
#   --duration: simulated s in lockstep, wall s in realtime; default the scenario's.
#   --params: ROS params file applied after the run's own (later wins).
#   --composition: one process per node, per actuator (default) or one for the loop;
#     the recorder always runs in its own process.
#   --respawn: start a process that exits during the run (not a plant, not the
#     recorder) again after 0.5 s, at most 5 times (as launch's respawn=True).
#   --print: print the run's params file and command lines, start nothing.
#   --from-source: run this checkout's modules instead of the installed executables.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case " $* " in *" -h "*|*" --help "*) sed -n '2,20p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;; esac
set +u
# shellcheck disable=SC1091
. "$repo/scripts/env.sh"
set -u
case " $* " in *" --from-source "*) export PYTHONPATH="$repo${PYTHONPATH:+:$PYTHONPATH}" ;; esac
exec python -m pneumatic_pwm_ctrl.launcher loop "$@"

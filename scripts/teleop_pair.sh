#!/usr/bin/env bash
# The force-position teleoperation pair (E7) as a ROS 2 graph:
#   /master: plant_sim (clock owner), force_controller, pwm_scheduler, operator_sim
#   /slave:  plant_sim (soft wall), position_controller, pwm_scheduler
#   /teleop_coordinator, /bag_recorder
# Records a bag, stops every process after the run (or on Ctrl-C / SIGTERM), prints
# the run's metrics. The wiring is core/loop/wiring.py's teleop_pair; this runs
# `pneumatic_graph pair` (pneumatic_pwm_ctrl/launcher).
#
# usage: scripts/teleop_pair.sh [--modes 3|7] [--clock lockstep|realtime] [--duration S]
#            [--bag DIR] [--domain-id N] [--params FILE] [--seed N] [--respawn]
#            [--composition node|actuator|single] [--rt-priority N] [--cpus LIST]
#            [--mlock] [--print] [--from-source] [--side master|slave|all] [--peer HOST]
#   --duration: simulated s in lockstep, wall s in realtime (default 20).
#   --params: ROS params file applied after the run's own (later wins).
#   --seed N: master plant seed N, slave N + 1 (as the offline runner).
#   --composition: one process per node, per actuator (default) or one for the loop;
#     the recorder always runs in its own process.
#   --respawn: start a process that exits during the run (not a plant, not the
#     recorder) again after 0.5 s, at most 5 times (as launch's respawn=True).
#   --print: print the run's params file and command lines, start nothing.
#   --side: start one side only, on the host it runs on (master: its nodes, the
#     coordinator, the recorder; slave: its nodes); --peer HOST: the other host,
#     DDS by ROS_STATIC_PEERS over UDPv4 (docs/teleop_delay.md, "Two hosts").
#   --from-source: run this checkout's modules instead of the installed executables.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case " $* " in *" -h "*|*" --help "*) sed -n '2,25p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;; esac
set +u
# shellcheck disable=SC1091
. "$repo/scripts/env.sh"
set -u
case " $* " in *" --from-source "*) export PYTHONPATH="$repo${PYTHONPATH:+:$PYTHONPATH}" ;; esac
exec python -m pneumatic_pwm_ctrl.launcher pair "$@"

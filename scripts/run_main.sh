#!/usr/bin/env bash
# README main command: bash scripts/run_main.sh [extra args for the main job]
# Sets up .venv (scripts/setup_env.sh), sources scripts/env.sh and runs the
# project's main job; its bag goes to runs/.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

bash "$repo/scripts/setup_env.sh"
set +u  # venv's activate and env.sh may read unset variables
# shellcheck disable=SC1091
. "$repo/scripts/env.sh"
set -u

export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
cd "$repo"
mkdir -p runs
stamp="$(date +%Y%m%d_%H%M%S)"

run() { echo "[run_main] $*"; "$@"; }

# The main job, one line: the ROS teleoperation pair (E7, 7 modes, lockstep, 20 s)
# as separate processes, recorded to runs/teleop_<stamp>, printing its metrics.
# The offline runner of the same experiment is
#   main_job() { run pneumatic_experiment --scenario E7 --controller MBC7 --bag "runs/e7_$stamp" "$@"; }
main_job() { run bash "$repo/scripts/teleop_pair.sh" --bag "runs/teleop_$stamp" "$@"; }

main_job "$@"

# Source this file (bash or zsh): `. scripts/env.sh`
# Activates the repo's .venv (created by scripts/setup_env.sh), puts its bin/
# on PATH and sets AMENT_PREFIX_PATH to it: the ROS 2 wheels do not, and
# ament_index / `ros2 run`-style lookups need it to find the packages
# (pneumatic_pwm_ctrl included) installed in the venv.
if [ -n "${BASH_SOURCE:-}" ]; then
    _pneumatic_env_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
else
    _pneumatic_env_dir="$(cd "$(dirname "$0")/.." && pwd)"
fi
if [ ! -f "$_pneumatic_env_dir/.venv/bin/activate" ]; then
    echo "env.sh: $_pneumatic_env_dir/.venv missing: run scripts/setup_env.sh first" >&2
    unset _pneumatic_env_dir
    return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
. "$_pneumatic_env_dir/.venv/bin/activate"
case ":${PATH}:" in
    *":$VIRTUAL_ENV/bin:"*) ;;
    *) PATH="$VIRTUAL_ENV/bin:$PATH" ;;
esac
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
export PATH AMENT_PREFIX_PATH
unset _pneumatic_env_dir

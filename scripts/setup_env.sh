#!/usr/bin/env bash
# Create or update the development environment: .venv at the repo root with
# the ROS 2 Jazzy wheels, colcon, the test tools and this package installed
# (non-editable, so its data_files land under the venv prefix).
# Idempotent: safe to run again; it reinstalls the package every time so that
# code changes are picked up. Override the interpreter with PYTHON=...
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$repo/.venv"

step() { printf '[setup_env] %s\n' "$*"; }

pick_python() {
    local cand
    for cand in ${PYTHON:-} python3.11 python3.12 python3; do
        # pyenv shims exist for versions that are not active: try them.
        if "$cand" -c 'import sys; sys.exit(sys.version_info[:2] not in ((3, 11), (3, 12)))' \
            >/dev/null 2>&1; then
            echo "$cand"
            return 0
        fi
    done
    return 1
}

if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c 'import sys' >/dev/null 2>&1; then
    step "venv exists: $venv ($("$venv/bin/python" -V 2>&1))"
else
    py="$(pick_python)" || {
        echo '[setup_env] error: need python 3.11 or 3.12 (set PYTHON=...)' >&2
        exit 1
    }
    step "creating venv $venv with $py ($("$py" -V 2>&1))"
    "$py" -m venv "$venv"
fi
# colcon run in the repo root must not crawl the venv (it holds package.xml files).
touch "$venv/COLCON_IGNORE"

pip=("$venv/bin/python" -m pip --disable-pip-version-check)

step 'installing dev/test requirements (requirements-dev.txt)'
"${pip[@]}" install -q -r "$repo/requirements-dev.txt"

step 'installing pneumatic_pwm_ctrl (pip install .)'
# pip builds the wheel in-tree; setuptools never prunes build/lib, so a module
# deleted from the sources would live on in the wheel: start clean.
rm -rf "$repo/build/lib" "$repo/build/lib_wrappers" "$repo"/build/bdist.* \
    "$repo"/*.egg-info
# pip always rebuilds and reinstalls a local directory, so code changes land.
"${pip[@]}" install -q "$repo"

step "done: source scripts/env.sh to use $venv"

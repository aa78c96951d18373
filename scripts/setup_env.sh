#!/usr/bin/env bash
# Creates (once) the project's virtual environment in .venv and installs the
# package with everything it needs from PyPI: ROS 2 Jazzy rclpy and messages
# (wheels), numpy, rosbags, ... and the test tools. Idempotent and quiet.
# Usage: source-free; prints the venv's python path on its last line.
set -euo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv="${RECKF_VENV:-$top/.venv}"
py="${PYTHON:-python3}"
if ! "$py" -c 'import sys; sys.exit(not ((3, 10) <= sys.version_info[:2] <= (3, 13)))'; then
  echo "reckf_ros needs Python 3.10-3.13 (the ROS 2 Jazzy wheels); $py is $("$py" -V 2>&1)" >&2
  exit 1
fi
stamp="$venv/.reckf_ros-installed"
if [ ! -x "$venv/bin/python" ]; then
  echo "setting up $venv (first run: about a minute)" >&2
  "$py" -m venv "$venv"
fi
if [ ! -f "$stamp" ] || [ "$top/setup.py" -nt "$stamp" ]; then
  log="$venv/pip-install.log"
  if ! { "$venv/bin/python" -m pip install --disable-pip-version-check --upgrade pip \
         && "$venv/bin/python" -m pip install --disable-pip-version-check -e "$top[ros,test]"; } >"$log" 2>&1; then
    cat "$log" >&2
    echo "installing the environment failed (log above, also in $log)" >&2
    exit 1
  fi
  touch "$stamp"
fi
echo "$venv/bin/python"

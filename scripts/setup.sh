#!/usr/bin/env bash
# Sets up everything hop_ros needs in ./.venv (Python 3.11, the pinned wheels of
# requirements.txt, hop_ros itself in editable mode), then puts the venv on PATH with the ROS
# defaults below. Safe to run again: it reinstalls only when requirements.txt or setup.py/cfg
# changed. Sourced by demo.sh and test.sh; `source scripts/setup.sh` in your shell works too
# (the install runs in a subshell, so your shell's options are left alone).
hop_ros_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

(
  set -euo pipefail
  root=$hop_ros_root
  venv="$root/.venv"
  find_python() {
    for candidate in "${PYTHON:-}" python3.11 python3; do
      [ -n "$candidate" ] || continue
      if command -v "$candidate" >/dev/null 2>&1 &&
         "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
        command -v "$candidate"; return 0
      fi
    done
    echo "setup: Python 3.11 is required (the ROS 2 Kilted wheels are cp311); set PYTHON=/path/to/python3.11" >&2
    return 1
  }
  if [ ! -x "$venv/bin/python" ]; then
    py=$(find_python)
    echo "setup: creating $venv with $py"
    "$py" -m venv "$venv"
  fi
  stamp="$venv/.hop_ros-installed"
  want=$(cat "$root/requirements.txt" "$root/setup.py" "$root/setup.cfg" | sha256sum | cut -d' ' -f1)
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "setup: installing pinned requirements (first run: about a minute)"
    pip=("$venv/bin/python" -m pip --quiet --disable-pip-version-check)
    "${pip[@]}" install --upgrade pip
    "${pip[@]}" install -r "$root/requirements.txt"
    "${pip[@]}" install --no-deps --no-build-isolation -e "$root"
    echo "$want" > "$stamp"
  fi
) || { echo "setup: failed" >&2; return 1 2>/dev/null || exit 1; }

# ROS defaults for everything started from here: DDS on loopback, a domain of our own unless the
# user chose one, and no RMW other than the Fast DDS the wheels ship.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 200) + 20 ))}"
if [ "${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}" != rmw_fastrtps_cpp ]; then unset RMW_IMPLEMENTATION; fi
export PATH="$hop_ros_root/.venv/bin:$PATH"

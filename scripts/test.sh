#!/usr/bin/env bash
# Set everything up, then run the whole test suite (model, ROS nodes over real DDS, bags) in the
# venv of HOP_ROS_DISTRO (default kilted; see scripts/setup.sh). Arguments go to pytest: paths
# to run only those, else every test under tests/ (setup.cfg's testpaths).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh"
cd "$root"
echo "test: ROS 2 $ROS_DISTRO ($(basename "$VIRTUAL_ENV")), ros2 CLI: $(command -v ros2 || echo 'not on PATH')"
exec "$VIRTUAL_ENV/bin/python" -m pytest -q -p no:cacheprovider "$@"

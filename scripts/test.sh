#!/usr/bin/env bash
# Set everything up, then run the whole test suite (model, ROS nodes over real DDS, bags) in the
# venv of HOP_ROS_DISTRO (default kilted; see scripts/setup.sh). Arguments go to pytest: paths
# to run only those, else every test under tests/ (setup.cfg's testpaths).
# Two pytest-xdist workers (HOP_ROS_TEST_WORKERS; 0 = one process), a test file each at a time so
# a module's shared run happens once; each worker has ROS domains of its own (tests/_domains.py).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh"
cd "$root"
echo "test: ROS 2 $ROS_DISTRO ($(basename "$VIRTUAL_ENV")), ros2 CLI: $(command -v ros2 || echo 'not on PATH'), workers: ${HOP_ROS_TEST_WORKERS:-2}"
workers=${HOP_ROS_TEST_WORKERS:-2}
case "$workers" in ''|*[!0-9]*) echo "test: HOP_ROS_TEST_WORKERS=$workers: expected a whole number" >&2; exit 2;; esac
parallel=(); [ "$workers" -eq 0 ] || parallel=(-n "$workers" --dist loadfile)
exec "$VIRTUAL_ENV/bin/python" -m pytest -q -p no:cacheprovider "${parallel[@]}" "$@"

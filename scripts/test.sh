#!/usr/bin/env bash
# Set everything up, then run the whole test suite (model, ROS nodes over real DDS, bags) in the
# venv of HOP_ROS_DISTRO (default kilted; see scripts/setup.sh). Arguments go to pytest: paths
# to run only those, else every test under tests/ (setup.cfg's testpaths).
# One pytest process by default, as CI runs it: two workers on this 2-core machine failed in a
# fresh-clone CI run (a realtime run missing its deadlines, a shm peer crashing at start), which
# the stress gate's one-process runs never did. HOP_ROS_TEST_WORKERS=N runs N pytest-xdist
# workers, a test file each at a time, each with ROS domains of its own (tests/_domains.py).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh"
cd "$root"
echo "test: ROS 2 $ROS_DISTRO ($(basename "$VIRTUAL_ENV")), ros2 CLI: $(command -v ros2 || echo 'not on PATH'), workers: ${HOP_ROS_TEST_WORKERS:-0}"
workers=${HOP_ROS_TEST_WORKERS:-0}
case "$workers" in ''|*[!0-9]*) echo "test: HOP_ROS_TEST_WORKERS=$workers: expected a whole number" >&2; exit 2;; esac
parallel=(); [ "$workers" -eq 0 ] || parallel=(-n "$workers" --dist loadfile)
exec "$VIRTUAL_ENV/bin/python" -m pytest -q -p no:cacheprovider "${parallel[@]}" "$@"

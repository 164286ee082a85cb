#!/usr/bin/env bash
# Set everything up, then run the whole test suite (model, ROS nodes over real DDS, bags) in the
# venv of HOP_ROS_DISTRO (default kilted; see scripts/setup.sh). Arguments go to pytest: paths
# to run only those, else every test under tests/ (setup.cfg's testpaths).
# HOP_ROS_TEST_WORKERS pytest-xdist workers (default 2, at most the cores; 0: one process) run
# the tests a file each at a time, each worker with ROS domains of its own (tests/_domains.py).
# The tests marked `serial` (realtime loops, which measure the wall clock) then run alone, in
# one process. The last line sums both runs, in pytest's words (.ci/run reads it).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh"
cd "$root"
cores=$(nproc 2>/dev/null || echo 1)
workers=${HOP_ROS_TEST_WORKERS:-$(( cores < 2 ? 0 : 2 ))}
case "$workers" in ''|*[!0-9]*) echo "test: HOP_ROS_TEST_WORKERS=$workers: expected a whole number" >&2; exit 2;; esac
echo "test: ROS 2 $ROS_DISTRO ($(basename "$VIRTUAL_ENV")), ros2 CLI: $(command -v ros2 || echo 'not on PATH'), workers: $workers"
pytest=("$VIRTUAL_ENV/bin/python" -m pytest -q -p no:cacheprovider)
if [ "$workers" -eq 0 ]; then
  exec "${pytest[@]}" "$@"
fi

logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
start=$SECONDS
# pytest's exit status 5 is "no tests collected": the paths given hold none of that kind.
phase() {  # NAME PYTEST-ARGS...: one run, its output shown and kept; its status returned
  local name=$1; shift
  local code=0
  "${pytest[@]}" "$@" 2>&1 | tee "$logs/$name" || code=${PIPESTATUS[0]}
  [ "$code" -ne 5 ] || code=0
  return "$code"
}
status=0
phase parallel -n "$workers" --dist loadfile -m 'not serial' "$@" || status=$?
# 2-4: interrupted, an internal error, a usage error: no second run.
case "$status" in 2|3|4) exit "$status";; esac
echo "test: the serial tests, alone"
phase serial -m serial "$@" || status=$?
declare -A total=([passed]=0 [failed]=0 [skipped]=0 [errors]=0)
source "$root/scripts/counts.sh"
for name in parallel serial; do
  line=$(tail -n 1 "$logs/$name")
  for kind in passed failed skipped errors; do
    total[$kind]=$(( ${total[$kind]} + $(pytest_count "$kind" "$line") ))
  done
done
echo "test: ${total[failed]} failed, ${total[passed]} passed, ${total[skipped]} skipped, ${total[errors]} errors in $(( SECONDS - start ))s"
exit "$status"

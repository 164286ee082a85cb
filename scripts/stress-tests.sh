#!/usr/bin/env bash
# The stress gate: run tests/ros and tests/bag ROUNDS times (default 5) as scripts/test.sh runs
# them (two pytest-xdist workers, then the serial tests alone; HOP_ROS_TEST_WORKERS=0: one
# process) while one core is kept busy by a hog this script starts and ends by its PID; print
# "N passed, N failed" per round.
# Usage: bash scripts/stress-tests.sh [ROUNDS] [pytest args...]
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh" || exit 1
source "$root/scripts/counts.sh"
cd "$root"
rounds=${1:-5}
shift || true
case "$rounds" in ''|*[!0-9]*) echo "stress-tests: ROUNDS=$rounds: expected a whole number" >&2; exit 2;; esac

# One busy core for as long as the rounds take, at most two hours; ended by PID on any exit.
timeout -k 5 7200 "$root/.venv/bin/python" -c 'while True: pass' &
hog=$!
log=
trap 'kill "$hog" 2>/dev/null; wait "$hog" 2>/dev/null; rm -rf "$log" "${PYTEST_DEBUG_TEMPROOT:-}"' EXIT
# Ctrl-C reaches every process of the job, pytest too, and ends every round, not only the one
# running; a TERM to this script alone takes effect once the running round has ended.
trap 'exit 130' INT
trap 'exit 143' TERM

total_failed=0
for round in $(seq 1 "$rounds"); do
  log=$(mktemp)
  # The round's test files (pytest's tmp_path: bags, node logs) under a root of its own, kept
  # with a failed round's output.
  export PYTEST_DEBUG_TEMPROOT=$(mktemp -d)
  bash "$root/scripts/test.sh" tests/ros tests/bag "$@" >"$log" 2>&1
  rc=$?
  # test.sh's last line sums its runs: "test: N failed, N passed, N skipped, N errors in ...".
  summary=$(tail -n 1 "$log")
  passed=$(pytest_count passed "$summary")
  failed=$(( $(pytest_count failed "$summary") + $(pytest_count errors "$summary") ))
  # A round that failed without counting a failure (setup, a crash of pytest) is one failure.
  [ "$rc" -eq 0 ] || [ "$failed" -gt 0 ] || failed=1
  echo "round $round: ${passed:-0} passed, ${failed:-0} failed"
  if [ "${failed:-0}" -gt 0 ]; then
    grep -E '^(FAILED|ERROR) ' "$log" | sed 's/^/  /'
    # The whole output of a failed round stays, for what the one-line summary cannot say.
    mkdir -p out
    kept="out/stress-round-$round-$(date +%Y%m%d-%H%M%S).log"
    cp "$log" "$kept"
    mv "$PYTEST_DEBUG_TEMPROOT" "${kept%.log}-files"
    echo "  output: $kept, its test files: ${kept%.log}-files"
    total_failed=$((total_failed + failed))
  fi
  rm -rf "$log" "$PYTEST_DEBUG_TEMPROOT"
done
echo "stress: $rounds round(s) with one core busy, $total_failed failure(s)"
[ "$total_failed" -eq 0 ]

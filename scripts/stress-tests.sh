#!/usr/bin/env bash
# The stress gate: run tests/ros and tests/bag ROUNDS times (default 5) while one core is kept
# busy by a hog this script starts and ends by its PID; print "N passed, N failed" per round.
# Usage: bash scripts/stress-tests.sh [ROUNDS] [pytest args...]
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh" || exit 1
cd "$root"
rounds=${1:-5}
shift || true
case "$rounds" in ''|*[!0-9]*) echo "stress-tests: ROUNDS=$rounds: expected a whole number" >&2; exit 2;; esac

# One busy core for as long as the rounds take, at most two hours; ended by PID on any exit.
timeout -k 5 7200 "$root/.venv/bin/python" -c 'while True: pass' &
hog=$!
log=
trap 'kill "$hog" 2>/dev/null; wait "$hog" 2>/dev/null; rm -f "$log"' EXIT
# Ctrl-C or a TERM ends every round, not only the one running (pytest stops its processes).
trap 'exit 130' INT
trap 'exit 143' TERM

total_failed=0
for round in $(seq 1 "$rounds"); do
  log=$(mktemp)
  "$root/.venv/bin/python" -m pytest tests/ros tests/bag -q -p no:cacheprovider "$@" >"$log" 2>&1
  passed=$(grep -Eo '[0-9]+ passed' "$log" | tail -1 | cut -d' ' -f1)
  failed=$(grep -Eo '[0-9]+ (failed|error)' "$log" | awk '{s+=$1} END {print s+0}')
  echo "round $round: ${passed:-0} passed, ${failed:-0} failed"
  if [ "${failed:-0}" -gt 0 ]; then
    grep -E '^(FAILED|ERROR) ' "$log" | sed 's/^/  /'
    # The whole output of a failed round stays, for what the one-line summary cannot say.
    mkdir -p out
    kept="out/stress-round-$round-$(date +%Y%m%d-%H%M%S).log"
    cp "$log" "$kept"
    echo "  output: $kept"
    total_failed=$((total_failed + failed))
  fi
  rm -f "$log"
done
echo "stress: $rounds round(s) with one core busy, $total_failed failure(s)"
[ "$total_failed" -eq 0 ]

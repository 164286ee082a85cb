#!/usr/bin/env bash
# Set everything up, then run the main demo: Tables 2 and 3 of the paper, reproduced from the
# committed patterns, with Figures 2-5 written to out/figures.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh"
cd "$root"
mkdir -p out
hop-ros reproduce --json out/reproduce.json --figures out/figures

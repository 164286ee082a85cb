#!/usr/bin/env bash
# Set everything up, then run the whole test suite (model, ROS nodes over real DDS, bags).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh"
cd "$root"
exec "$root/.venv/bin/python" -m pytest tests -q -p no:cacheprovider "$@"

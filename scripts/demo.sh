#!/usr/bin/env bash
# Set everything up, then run the main demo: the ROS 2 suite (simulator, actuator, activation
# pattern, analysis; one OS process each, real DDS on loopback) hopping M[hill,hill] from 1.12 m
# with perturbations every 4 hops, the apexes recorded to a rosbag2/MCAP bag, and the live
# return-map slope S printed beside the core's offline value; then the bag's contents and a plot
# of it. Extra arguments go to `hop-ros suite`. HOP_ROS_DISTRO=jazzy runs it on ROS 2 Jazzy
# (default kilted).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/setup.sh"
cd "$root"
run="out/demo-$(date +%Y%m%d-%H%M%S)"
mkdir -p "$run"
echo "demo: ROS 2 $ROS_DISTRO, ROS_DOMAIN_ID=$ROS_DOMAIN_ID, output in $run/"
hop-ros suite --fl hill --fv hill --hops 20 --release-height 1.12 \
  --record "$run/bag" --summary-json "$run/summary.json" --log-dir "$run/logs" "$@"
echo
hop-ros bag info "$run/bag"
hop-ros plot "$run/bag" -o "$run/return_map.png"

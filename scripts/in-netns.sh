#!/usr/bin/env bash
# Runs a command in a network namespace of its own, with only `lo`, multicast on and
# a multicast route on it: DDS discovery (ROS 2) then stays on this machine. In the
# host's namespace `lo` has no multicast, and a DDS participant would multicast on
# the external interface instead.
#
#   scripts/in-netns.sh target/release/vservo run --config configs/ros2-sim.toml --until-converged
#
# Needs root, or unprivileged user namespaces (`unshare --user --map-root-user`).
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 COMMAND [ARGS...]" >&2; exit 2; }
setup='ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec "$@"'
if [ "$(id -u)" -eq 0 ]; then
  exec unshare --net -- bash -c "$setup" in-netns "$@"
else
  exec unshare --user --map-root-user --net -- bash -c "$setup" in-netns "$@"
fi

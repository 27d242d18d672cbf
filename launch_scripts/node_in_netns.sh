#!/bin/sh
# Start `rheograsp node` with the default scene and the scripted grasp client
# in a network namespace of their own, for machines without a network (or to
# keep DDS discovery off the LAN). Needs root (unshare --net) and
# `pip install cyclonedds`. Nothing leaves the namespace's loopback.
#
#   sudo launch_scripts/node_in_netns.sh [CONFIG] [-- grasp_client.py args]
#
# RHEOGRASP (default: rheograsp on PATH, else target/release/rheograsp).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
config=${1:-$here/../config/node.toml}
[ $# -gt 0 ] && shift
[ "${1:-}" = "--" ] && shift
bin=${RHEOGRASP:-$(command -v rheograsp || echo "$here/../target/release/rheograsp")}
exec unshare --net -- sh -c '
  set -eu
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
  # Cyclone DDS treats lo as unicast-only unless told otherwise
  export CYCLONEDDS_URI="<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"lo\" multicast=\"true\"/></Interfaces></General></Domain></CycloneDDS>"
  bin=$1; config=$2; here=$3; shift 3
  "$bin" node --config "$config" --require-loopback-only &
  node=$!
  trap "kill $node 2>/dev/null" EXIT
  python3 "$here/grasp_client.py" "$@"
' sh "$bin" "$config" "$here" "$@"

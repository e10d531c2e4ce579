#!/usr/bin/env bash
# Two "hosts" on one machine for trying a lab deployment: network namespaces joined by a veth link, each with its
# end named lab0 (the interface deploy/lab/cyclonedds-lab.xml uses): A = 10.77.0.1, B = 10.77.0.2.
#   bash deploy/lab/netns.sh up [A B]     create them (as root; names default helisim-a, helisim-b)
#   bash deploy/lab/netns.sh down [A B]   remove them
# Then run a service in one: nsenter --net=/run/netns/helisim-b build/bin/helisim-controller --config deploy/lab/cyclonedds-lab.xml ...
# or let `helisim run --scenario deploy/lab/two-hosts.toml` start each service in its namespace.
set -euo pipefail
action=${1:-}
a=${2:-helisim-a}
b=${3:-helisim-b}
case "$action" in
  up)
    ip netns add "$a"
    ip netns add "$b"
    ip link add "$a-0" type veth peer name "$b-0"
    ip link set "$a-0" netns "$a"
    ip link set "$b-0" netns "$b"
    # nsenter rather than `ip -n` / `ip netns exec`: those remount /sys, which fails in a chroot.
    in_ns() { local ns=$1; shift; nsenter --net="/run/netns/$ns" "$@"; }
    in_ns "$a" ip link set "$a-0" name lab0
    in_ns "$b" ip link set "$b-0" name lab0
    in_ns "$a" ip addr add 10.77.0.1/24 dev lab0
    in_ns "$b" ip addr add 10.77.0.2/24 dev lab0
    for ns in "$a" "$b"; do
      in_ns "$ns" ip link set lo up
      in_ns "$ns" ip link set lab0 up
    done
    echo "netns: $a (10.77.0.1) and $b (10.77.0.2) joined on lab0"
    ;;
  down)
    ip netns del "$a" 2>/dev/null || true
    ip netns del "$b" 2>/dev/null || true
    ;;
  *)
    echo "usage: bash deploy/lab/netns.sh up|down [A B]" >&2
    exit 2
    ;;
esac

#!/usr/bin/env bash
# A lab of "hosts" on this machine, for tests and benchmarks across hosts
#: N network namespaces, each with one interface eth0 on a
# bridge that lives in a namespace of its own, addresses 10.77.<lab>.<i>/24
# that exist nowhere else, multicast allowed. No traffic leaves the
# namespaces the lab made; nothing of the machine's own network changes.
#   scripts/netlab.sh up NAME N       # NAME-h1 .. NAME-hN and NAME-sw
#   scripts/netlab.sh exec NAME I CMD...   # run CMD on host I
#   scripts/netlab.sh link NAME I up|down  # plug host I in or out
#   scripts/netlab.sh addr NAME I          # host I's address
#   scripts/netlab.sh down NAME            # remove everything NAME made
#   scripts/netlab.sh check                # exit 0 when namespaces can be made here
# NAME: at most 8 letters, digits or '-' (interface names are short).
# Needs root (CAP_NET_ADMIN) and iproute2.
set -euo pipefail

usage() { sed -n '2,14p' "$0" >&2; exit 2; }
name_ok() { [[ $1 =~ ^[a-z0-9-]{1,8}$ ]] || { echo "netlab: bad lab name '$1'" >&2; exit 2; }; }
# The third octet: a number from the name, so that two labs never share addresses.
octet() { echo $(( $(cksum <<< "$1" | cut -d' ' -f1) % 200 + 20 )); }

cmd=${1:-}
case "$cmd" in
check)
  probe="mtprobe$$"
  ip netns add "$probe" 2> /dev/null || { echo "netlab: cannot create network namespaces here" >&2; exit 1; }
  ip netns del "$probe"
  ;;
up)
  name=${2:-}; n=${3:-}
  name_ok "$name"
  [[ $n =~ ^[0-9]+$ ]] && ((n >= 1 && n <= 16)) || { echo "netlab: 1 to 16 hosts" >&2; exit 2; }
  o=$(octet "$name")
  sw="$name-sw"
  trap '"$0" down "$name"' ERR # half a lab is no lab: a failed step removes it all
  ip netns add "$sw"
  ip -n "$sw" link set lo up
  ip -n "$sw" link add br0 type bridge
  # Without a querier, snooping would hold multicast back: flood it.
  ip -n "$sw" link set br0 type bridge mcast_snooping 0
  ip -n "$sw" link set br0 up
  for ((i = 1; i <= n; i++)); do
    h="$name-h$i"
    ip netns add "$h"
    ip -n "$h" link set lo up
    ip link add "mt$name$i" netns "$sw" type veth peer name eth0 netns "$h"
    ip -n "$sw" link set "mt$name$i" master br0 up
    ip -n "$h" addr add "10.77.$o.$i/24" dev eth0
    ip -n "$h" link set eth0 up multicast on
    # Multicast (DDS discovery) leaves by eth0; there is no other route out.
    ip -n "$h" route add 224.0.0.0/4 dev eth0
  done
  ;;
exec)
  name=${2:-}; i=${3:-}
  name_ok "$name"
  shift 3
  exec ip netns exec "$name-h$i" "$@"
  ;;
link)
  name=${2:-}; i=${3:-}; state=${4:-}
  name_ok "$name"
  [[ $state == up || $state == down ]] || usage
  ip -n "$name-sw" link set "mt$name$i" "$state"
  ;;
addr)
  name=${2:-}; i=${3:-}
  name_ok "$name"
  echo "10.77.$(octet "$name").$i"
  ;;
down)
  name=${2:-}
  name_ok "$name"
  for ns in $(ip netns list | awk '{print $1}' | grep -E "^$name-(h[0-9]+|sw)$" || true); do
    # Whatever still runs in a host of the lab goes with it.
    for pid in $(ip netns pids "$ns" 2> /dev/null); do kill -9 "$pid" 2> /dev/null || true; done
    ip netns del "$ns"
  done
  ;;
*) usage ;;
esac

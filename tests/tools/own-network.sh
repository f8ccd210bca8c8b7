#!/usr/bin/env bash
# Runs a command in a network namespace of its own with only a loopback
# interface (as tests/own_network.cpp does for the C++ test programs), so
# that nothing else on the machine can reach its DDS participants or ports.
# Without the privilege to make one, runs it on the machine's loopback.
#   tests/tools/own-network.sh COMMAND [ARGS...]
set -euo pipefail
if [[ "${MOTIONTRACK_TEST_SHARED_NETWORK:-0}" == 0 ]] && unshare --net true 2> /dev/null; then
  exec unshare --net bash -c 'ip link set lo up && exec "$@"' own-network "$@"
fi
echo "own-network.sh: on the machine's own loopback (no network namespace allowed)" >&2
exec "$@"

#!/usr/bin/env bash
# The IDL is portable: a second vendor's generator (eProsima's fastddsgen,
# Debian's) accepts net/motiontrack.idl and names the members as Cyclone's
# idlc does ("box", not "_box": the underscore only escapes the name).
# Exit 77 (ctest: skipped) with the reason when fastddsgen is not installed.
set -euo pipefail
idl=${1:?usage: idl_second_generator.sh net/motiontrack.idl}
if ! command -v fastddsgen > /dev/null; then
  echo "skipped: fastddsgen is not installed (scripts/install-deps.sh installs it)"
  exit 77
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# Its temporary files (the preprocessed IDL) go there too, and the JVM
# writes no perf data into /tmp.
export JAVA_TOOL_OPTIONS=-XX:-UsePerfData
if ! fastddsgen -d "$out" -t "$out" -replace "$idl" > "$out/log" 2>&1 || grep -qi "error" "$out/log"; then
  cat "$out/log"
  echo "FAIL: fastddsgen refused $idl"
  exit 1
fi
header="$out/$(basename "${idl%.idl}").h"
for member in "void box(" "void predicted(" "void stream_id("; do
  if ! grep -q "$member" "$header"; then
    echo "FAIL: $header has no member accessor '$member'"
    exit 1
  fi
done
if grep -q "void _box(" "$header"; then
  echo "FAIL: the escaped name _box reached the generated code"
  exit 1
fi
echo "fastddsgen accepts $idl; members as in Cyclone's generated code"

#!/usr/bin/env bash
# Fuzzes every parser that takes input from outside (tests/fuzz/*.cpp) with
# libFuzzer, AddressSanitizer and UndefinedBehaviorSanitizer (clang), each
# for SECONDS, starting from tests/fuzz/corpus/<target>/ (the seeds stay
# unchanged: new inputs go to a scratch copy). Fails on the first crash,
# leak, sanitizer report or timeout, and leaves the input that caused it in
# BUILD_DIR/artifacts/ (make it a corpus entry and a test). Prints each
# target's executions, and writes them to BUILD_DIR/fuzz-summary.txt.
#   scripts/fuzz.sh [SECONDS (20)] [BUILD_DIR (build-fuzz)] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
build=${2:-build-fuzz}
shift $(( $# > 2 ? 2 : $# ))
targets=("$@")
if ((${#targets[@]} == 0)); then
  targets=(fuzz_server_config fuzz_gateway_config fuzz_onnx_rewrite fuzz_onnx_program
           fuzz_mask_rle fuzz_recording_line fuzz_mot_file fuzz_text_limits fuzz_web_requests
           fuzz_dds_command fuzz_video_file fuzz_image_header fuzz_class_names)
fi
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_COMPILER=clang++ -DMOTIONTRACK_FUZZ=ON -DMOTIONTRACK_BUILD_TESTS=OFF > /dev/null
cmake --build "$build" --target "${targets[@]}"
mkdir -p "$build/artifacts"
summary=${MOTIONTRACK_FUZZ_SUMMARY:-$build/fuzz-summary.txt}
: > "$summary"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
for t in "${targets[@]}"; do
  scratch=$(mktemp -d)
  cp -r "tests/fuzz/corpus/$t/." "$scratch/"
  log="$build/$t.log"
  # -timeout: one input taking over 10 s is a hang; -rss_limit_mb: memory
  # exhaustion is a finding too.
  if ! "$build/tests/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix="$build/artifacts/$t-" -print_final_stats=1 "$scratch" > "$log" 2>&1; then
    tail -40 "$log"
    echo "fuzz.sh: $t FAILED (input in $build/artifacts/, log $log)"
    rm -rf "$scratch"
    exit 1
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
  corpus=$(find "$scratch" -type f | wc -l)
  line="$t: $runs executions in ${seconds} s, 0 crashes, corpus $corpus inputs"
  echo "$line" | tee -a "$summary"
  rm -rf "$scratch"
done
echo "fuzz.sh: ${#targets[@]} targets, 0 crashes"

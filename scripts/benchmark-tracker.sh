#!/usr/bin/env bash
# The tracking-core benchmark: every variant and peer
# side by side in one run per setting, NanoTrack v2, one thread. Writes
# JSON, tables and plots into benchmarks/ with the machine and date.
#   scripts/benchmark-tracker.sh [BUILD_DIR [SETTING...]]
# SETTING: stride1, stride3 (the 20 developer clips), mot-s1, mot-s3 (the
# crowd clip), live (the live path checked against the evaluator's); default
# all five. REPEAT=N sets the timing repeats (default 3). Each stride also
# runs REPLICATES-1 more times (default 5 in all) with every initialisation
# box moved by up to 0.01 px (--init-jitter, seeds 1..): the per-clip figures
# of one run carry the tracker's chaotic noise, and the bootstrap comparison
# against the baseline (<setting>.stats.md) averages the replicates per clip.
# Needs the models and data: MOTIONTRACK_MODELS / MOTIONTRACK_DATA, or
# ../shared next to the checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
eval_bin="$build/tools/motiontrack-eval"
data=${MOTIONTRACK_DATA:-$(cd .. && pwd)/shared/data}
out=benchmarks
mkdir -p "$out"
[[ -x $eval_bin ]] || { echo "build first: $eval_bin not found" >&2; exit 1; }
[[ -d $data/sequences ]] || { echo "no sequences at $data/sequences (set MOTIONTRACK_DATA)" >&2; exit 1; }

variants=baseline,asr,md+asr,mp,md+mp,full,csrt,kcf
seqs=("$data"/sequences/*/)
machine_info() {
  echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, $(free -g | awk '/Mem:/{print $2}') GiB"
  echo "opencv: $(pkg-config --modversion opencv4)"
  echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "repeats: ${REPEAT:-3}"
}

run() {  # name, extra args...
  local name=$1; shift
  echo "== $name" >&2
  machine_info > "$out/$name.txt"
  "$eval_bin" "$@" --detector nanotrack-v2 --threads 1 --variants "$variants" --repeat "${REPEAT:-3}" -q \
    --json "$out/$name.json" | tee -a "$out/$name.txt"
}
replicates() {  # name, extra args...: the jittered replicates (NanoTrack variants, no timing)
  local name=$1; shift
  for ((k = 1; k < ${REPLICATES:-5}; k++)); do
    echo "== $name replicate $k" >&2
    "$eval_bin" "$@" --detector nanotrack-v2 --threads 1 --variants "${variants%,csrt,kcf}" \
      --init-jitter 0.01 --jitter-seed "$k" -q --json "$out/$name-r$k.json" > /dev/null
  done
}
stats() {  # name: the bootstrap comparison against the baseline, replicates averaged
  python3 scripts/eval-stats.py "$out/$1.json" "$out/$1"-r*.json --json "$out/$1.stats.json" \
    > "$out/$1.stats.md"
  cat "$out/$1.stats.md"
}
settings=("${@:2}")
((${#settings[@]})) || settings=(stride1 stride3 mot-s1 mot-s3 live)
for s in "${settings[@]}"; do
  case $s in
    stride1) run stride1 "${seqs[@]}" --stride 1 --plot "$out/stride1-vot_car1.png" --plot-sequence vot_car1 &&
      replicates stride1 "${seqs[@]}" --stride 1 && stats stride1 ;;
    stride3) run stride3 "${seqs[@]}" --stride 3 --plot "$out/stride3-vot_car1.png" --plot-sequence vot_car1 &&
      replicates stride3 "${seqs[@]}" --stride 3 && stats stride3 ;;
    mot-s1) run mot-s1 "$data"/multi/tud_stadtmitte_a --stride 1 ;;
    mot-s3) run mot-s3 "$data"/multi/tud_stadtmitte_a --stride 3 ;;
    live)  # the live path against the evaluator's, box for box
      machine_info > "$out/live-check.txt"
      "$eval_bin" --live "$data"/sequences/vot_book "$data"/sequences/davis_soapbox \
        "$data"/multi/tud_stadtmitte_a --detector nanotrack-v2 --variants baseline,full \
        --workers 3 --json "$out/live-check.json" | tee -a "$out/live-check.txt" ;;
    *) echo "unknown setting $s (stride1, stride3, mot-s1, mot-s3, live)" >&2; exit 1 ;;
  esac
done

#!/usr/bin/env bash
# The motion model's floor measured on the whole developer set: the 20
# clips of ../shared/data/sequences and the 36 sequences
# scripts/build-more-sequences.py builds (../data-extra), at strides 1 and 3,
# every run with 5 replicates (--replicates 5: the run plus four with the
# boxes moved by up to 0.01 px), and the crowd clips (TUD and the
# moving-camera ETH-Sunnyday). Two evaluator processes side by side per
# setting: "off", the variants as they were (the search always at the
# prediction, one search, no lost-and-found), and "on", as shipped (the
# search follows the prediction only beyond predict_min_shift, the plain
# search beside it, lost and found). SETTINGS picks some (default all four:
# stride1 stride3 mot-s1 mot-s3); SIDES=on runs the shipped side only.
# Writes benchmarks/second-search/<setting>-{off,on}.json and .txt, then the
# bootstrap comparisons (scripts/eval-stats.py).
#   scripts/benchmark-second-search.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
eval_bin="$build/tools/motiontrack-eval"
data=${MOTIONTRACK_DATA:-$(cd .. && pwd)/shared/data}
extra=${MOTIONTRACK_EXTRA_DATA:-$(cd .. && pwd)/data-extra}
out=benchmarks/second-search
mkdir -p "$out"
[[ -x $eval_bin ]] || { echo "build first: $eval_bin not found" >&2; exit 1; }
[[ -d $extra/sequences ]] || { echo "no $extra/sequences: run scripts/build-more-sequences.py" >&2; exit 1; }
seqs=("$data"/sequences/*/ "$extra"/sequences/*/)
multi=("$data"/multi/tud_stadtmitte_a "$extra"/multi/eth_sunnyday)
header() {
  echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, $(free -g | awk '/Mem:/{print $2}') GiB"
  echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
}
pair() {  # setting, replicates, dirs... : off and on side by side
  local name=$1 reps=$2; shift 2
  if [[ ${SIDES:-off,on} == *off* ]]; then
    header > "$out/$name-off.txt"
    "$eval_bin" "$@" --detector nanotrack-v2 --threads 1 --variants baseline,asr,mp,md+mp,full \
      --no-second-search --no-lost-and-found --predict-min-shift 0 --replicates "$reps" -q \
      --json "$out/$name-off.json" >> "$out/$name-off.txt" &
  fi
  header > "$out/$name-on.txt"
  "$eval_bin" "$@" --detector nanotrack-v2 --threads 1 --variants baseline,mp,md+mp,full \
    --replicates "$reps" -q --json "$out/$name-on.json" >> "$out/$name-on.txt"
  wait
}
for s in ${SETTINGS:-stride1 stride3 mot-s1 mot-s3}; do
  case $s in
    stride1) pair stride1 5 "${seqs[@]}" --stride 1 ;;
    stride3) pair stride3 5 "${seqs[@]}" --stride 3 ;;
    mot-s1) pair mot-s1 1 "${multi[@]}" --stride 1 ;;
    mot-s3) pair mot-s3 1 "${multi[@]}" --stride 3 ;;
    *) echo "unknown setting $s" >&2; exit 1 ;;
  esac
done
for s in stride1 stride3; do
  [[ -f $out/$s-on.json ]] || continue
  python3 scripts/eval-stats.py "$out/$s-on.json" > "$out/$s-on.stats.md"
  [[ -f $out/$s-off.json ]] || continue
  python3 scripts/eval-stats.py "$out/$s-off.json" > "$out/$s-off.stats.md"
  # Each variant as shipped ("on", the second file) against itself as it was.
  python3 scripts/eval-stats.py "$out/$s-off.json" --against "$out/$s-on.json" > "$out/$s-on-vs-off.stats.md"
done

#!/usr/bin/env python3
"""Leave-one-clip-out choice among candidate configurations, from runs already made.

Each candidate is a name and globs of its motiontrack-eval JSON files (replicates: runs that
differ only in --jitter-seed; a file may hold the 20 clips, the crowd clip or both).
The first candidate is the reference. The scores and the rule are scripts/cross-validate.py's:
per clip the tracking score A·exp(-30·F/N) or the prediction score 1 - pos_err / zero-velocity
error of the variant full, averaged over a candidate's files; for each held-out clip the
candidate best on the other clips is scored on it, against the reference. A choice made for
prediction counts only if the clips it is chosen for lose no tracking; the last column says.

    scripts/choose-loo.py --candidate 'RHO, 0.5' 'x/now-?.json' 'x/crowd-now-*.json' \\
                          --candidate 'LO-RANSAC, 0.5' 'x/lo256-?.json' 'x/crowd-lo256-*.json' ...
"""
import argparse
import glob
import os
import sys
from importlib import import_module

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
cv = import_module("cross-validate")
stats = import_module("eval-stats")


def clip_means(files, kind):
    """Per clip, the score averaged over the files that hold the clip."""
    sums, counts = {}, {}
    for f in files:
        for clip, value in cv.clip_scores(f, kind).items():
            sums[clip] = sums.get(clip, 0.0) + value
            counts[clip] = counts.get(clip, 0) + 1
    return {c: sums[c] / counts[c] for c in sums}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--candidate", nargs="+", action="append", metavar="NAME GLOB",
                    required=True,
                    help="a candidate's name and the globs of its runs; the first is the reference")
    args = ap.parse_args()
    files = {}
    for name, *patterns in args.candidate:
        files[name] = sorted(f for p in patterns for f in glob.glob(p))
    for name, found in files.items():
        if not found:
            sys.exit(f"no runs for candidate {name}")
    names = list(files)
    ref = names[0]
    print("| score | in-sample mean per candidate | LOO choices | held-out gain [90 % CI] | "
          "held-out tracking of the choices [90 % CI] |")
    print("|---|---|---|---|---|")
    track = {n: clip_means(files[n], "track") for n in names}
    for kind in ("track", "predict"):
        score = track if kind == "track" else {n: clip_means(files[n], kind) for n in names}
        clips = sorted(set.intersection(*(set(score[n]) for n in names)))

        choices = {c: cv.best_value(score, clips, names, ref, c) for c in clips}
        gain = stats.bootstrap([score[choices[c]][c] - score[ref][c] for c in clips])
        on_track = stats.bootstrap([track[choices[c]][c] - track[ref][c] for c in clips])
        counts = {}
        for c in clips:
            counts[choices[c]] = counts.get(choices[c], 0) + 1
        means = ", ".join(f"{n} {sum(score[n][c] for c in clips) / len(clips):.4f}" for n in names)
        print(f"| {kind} ({len(clips)} clips) | {means} | "
              f"{', '.join(f'{k} ×{v}' for k, v in counts.items())} | "
              f"{gain[0]:+.4f} [{gain[1]:+.4f}, {gain[2]:+.4f}] | "
              f"{on_track[0]:+.4f} [{on_track[1]:+.4f}, {on_track[2]:+.4f}] |")


if __name__ == "__main__":
    main()

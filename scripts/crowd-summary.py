#!/usr/bin/env python3
"""Mean ± standard deviation of the crowd clip's figures over replicate runs.

    scripts/crowd-summary.py [--variant full] NAME=GLOB [NAME=GLOB ...]

Each GLOB names motiontrack-eval JSON files of the MOT crowd clip (one per
replicate seed); the clip's own entry (not its per-identity ones) is read.
Prints one Markdown row per NAME: accuracy, EAO, failures and identity swaps.
"""
import argparse
import glob
import json
import statistics
import sys

FIGURES = ["accuracy", "eao", "failures", "id_swaps"]


def clip_entry(path, variant):
    sequences = json.load(open(path))["variants"][variant]["sequences"]
    whole = [name for name in sequences if "/" not in name]
    if len(whole) != 1:
        sys.exit(f"{path}: expected one crowd clip, found {whole}")
    return sequences[whole[0]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="full")
    ap.add_argument("runs", nargs="+", metavar="NAME=GLOB")
    args = ap.parse_args()
    print(f"| {args.variant} | runs | " + " | ".join(FIGURES) + " |")
    print("|---|---|" + "---|" * len(FIGURES))
    for spec in args.runs:
        name, _, pattern = spec.partition("=")
        paths = sorted(glob.glob(pattern))
        if not paths:
            sys.exit(f"{name}: no files match {pattern}")
        rows = [clip_entry(p, args.variant) for p in paths]
        cells = []
        for f in FIGURES:
            values = [r[f] for r in rows]
            sd = statistics.stdev(values) if len(values) > 1 else 0.0
            digits = 1 if f in ("failures", "id_swaps") else 3
            cells.append(f"{statistics.mean(values):.{digits}f} ± {sd:.{digits}f}")
        print(f"| {name} | {len(rows)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

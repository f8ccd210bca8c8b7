#!/usr/bin/env python3
"""Chooses MotionTrack's tuned values by leave-one-clip-out cross-validation.

Every clip of the developer set (the 20 single-target sequences and the MOT
crowd clip, which counts as one clip) is run once per candidate value with
motiontrack-eval (variant full, NanoTrack v2, strides 1 and 3), one
parameter at a time with the others at their defaults. A clip's score is
VOT's accuracy-robustness product A·exp(-30·F/N) (A: accuracy, frame-pooled
for the MOT clip; F failures over N processed frames; 30 is VOT's
robustness sensitivity), averaged over the two strides.

A second score judges the motion prediction: 1 − pos_err / zero-velocity
error per clip (the predicted centre before detection against the previous
output taken as the prediction), averaged over the two strides.

Leave one sequence out: for each clip, the value with the best mean score on
the clips of the other sequences is chosen (UAV123's sub-sequences cut from
one recording are one sequence) (ties go to the reference value) and scored on
the held-out clip. The cross-validated gain of tuning is the mean held-out
score minus the held-out score of the reference value (the paper's or
upstream's where there is one, else the earlier default), with a 90 %
bootstrap interval over clips. The tuned value stays only where that
interval excludes 0: on the tracking score, or on the prediction score
while tracking loses nothing (the held-out tracking gain of the values
chosen for prediction is not negative on average). Otherwise the
reference value is kept.

    scripts/cross-validate.py [--build build] [--out benchmarks/cv] [--params a,b] [--jobs 2]
                              [--replicates N] [--extra ../data-extra]

--extra DIR adds the sequences and crowd clips scripts/build-more-sequences.py
built there (each crowd clip counts as one clip).

--replicates N runs every point N times, the first as it is and the others
with each initialisation box moved by up to 0.01 px (motiontrack-eval
--init-jitter, seeds 1..N-1), and averages a clip's scores over them. One
run's per-clip scores carry the tracker's chaotic noise (a sub-pixel change
at the start can move a clip by several hundredths); averaging replicates
shrinks it, so a decision does not hang on one seed.

Results: OUT/<param>=<value>-s<stride>.json (motiontrack-eval output, reused
when present), OUT/centre.json (the centre they were run around: a folder of
another centre is refused) and OUT/cv.json, OUT/cv.md (the decisions).
"""
import argparse
import concurrent.futures as cf
import glob
import json
import math
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from importlib import import_module

stats = import_module("eval-stats")

# name: (motiontrack-eval flag, candidates, reference value, why the reference)
PARAMS = {
    "theta_d": ("--theta-d", [0.2, 0.35, 0.5], 0.35, "earlier default; no value in the paper"),
    "velocity_damping": ("--velocity-damping", [0.5, 0.75, 1.0], 1.0, "paper: constant velocity"),
    "mix_static": ("--mix-static", [True, False], False, "paper: Kalman prediction alone"),
    "avoid_others": ("--avoid-others", [True, False], False, "paper/upstream: no discount"),
    "region_sigmas": ("--region-sigmas", [0.0, 3.0], 0.0, "paper: S from the speed alone"),
    "theta_v": ("--theta-v", [2.0, 4.0, 8.0], 4.0, "earlier default"),
    "mix_power": ("--mix-power", [1.0, 3.0], 1.0, "inverse-variance weighting"),
    "predict_scale": ("--predict-scale", [True, False], False, "upstream: size prior = last size"),
    "q_accel": ("--q-accel", [0.05, 0.1, 0.2], 0.1, "fitted to ground-truth acceleration"),
    "r_pos": ("--r-pos", [0.01, 0.02, 0.05], 0.02, "fitted to NanoTrack's centre error"),
    "static_ratio": ("--static-ratio", [0.0, 0.9], 0.0, "paper: H always fitted"),
    "max_outlier_ratio": ("--max-outlier-ratio", [0.5, 0.8], 0.5, "between the first value, 0.3, and the tuned 0.8; no value in the paper"),
    "second_search": ("--second-search", [True, False], False, "paper: one search, at the prediction"),
    "second_search_gap": ("--second-search-gap", [0.1, 0.25, 0.5], 0.25, "chosen before measuring: a quarter of the target"),
    "predict_min_shift": ("--predict-min-shift", [0.0, 0.1, 0.25, 0.5], 0.0, "paper: the search always at the prediction"),
    "lost_and_found": ("--lost-and-found", [True, False], False, "paper: a coasting target searched at its prediction only"),
    "reacquire_score": ("--reacquire-score", [0.6, 0.8, 0.9], 0.8, "chosen before measuring: well above θd"),
}
# The centre of the one-at-a-time search: every run passes all of these,
# with the one parameter under test replaced, so the results do not depend
# on the binary's defaults. They are the tracker's shipped defaults
# (TrackerParams, KalmanParams, CameraMotionParams), so each decision is
# made next to the values it ships with; a candidate equal to its centre
# value is the one shared "default" run. benchmarks/cv-centre/ (2026-12-21)
# ran around the values shipped before its own decisions, q_accel 0.2 and
# mix_power 3, which it sent back to 0.1 and 1. (Until then the centre was
# the defaults of commit 63f6b00, which differed in seven values.)
HELD = {"theta_d": 0.35, "velocity_damping": 1.0, "mix_static": True, "avoid_others": False,
        "region_sigmas": 0.0, "theta_v": 4.0, "q_accel": 0.1, "r_pos": 0.02,
        "static_ratio": 0.0, "max_outlier_ratio": 0.5, "mix_power": 1.0,
        "predict_scale": False, "second_search": False, "second_search_gap": 0.25,
        "predict_min_shift": 0.25,
        "lost_and_found": True, "reacquire_score": 0.8}
STRIDES = [1, 3]
SENSITIVITY = 30.0


def flag_args(flag, value):
    if isinstance(value, bool):
        return [flag if value else "--no-" + flag[2:]]
    return [flag, str(value)]


def run_point(build, data, extra, out, name, value, stride, rep=0):
    is_default = HELD.get(name) == value
    suffix = f"-r{rep}" if rep else ""
    path = os.path.join(out, (f"default-s{stride}" if is_default else f"{name}={value}-s{stride}") + suffix + ".json")
    if os.path.exists(path):
        return path
    flag = PARAMS[name][0]
    seqs = sorted(glob.glob(os.path.join(data, "sequences", "*/")))
    mot = [os.path.join(data, "multi", "tud_stadtmitte_a")]
    if extra:
        seqs += sorted(glob.glob(os.path.join(extra, "sequences", "*/")))
        mot += sorted(glob.glob(os.path.join(extra, "multi", "*/")))
    cmd = [os.path.join(build, "tools", "motiontrack-eval"), *seqs, *mot, "--detector",
           "nanotrack-v2", "--threads", "1", "--variants", "full", "--stride", str(stride), "-q",
           "--json", path + ".tmp"]
    for other, held in HELD.items():
        cmd += flag_args(PARAMS[other][0], value if other == name else held)
    if rep:
        cmd += ["--init-jitter", "0.01", "--jitter-seed", str(rep)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    os.replace(path + ".tmp", path)
    return path


def clip_scores(path, kind="track"):
    """Per clip: the tracking score (kind "track"), or the prediction score
    1 − pos_err / pos_err_zero_velocity (kind "predict"; 0 is as good as
    zero velocity, higher is better)."""
    doc = json.load(open(path))
    out = {}
    rows = doc["variants"]["full"]["sequences"]
    for clip, m in rows.items():
        if "/id" in clip:
            continue
        multi = any(k.startswith(clip + "/id") for k in rows)
        # Many targets: every target-frame alike (frame-pooled), as the issue asks.
        acc = m["accuracy_pooled"] if multi else m["accuracy"]
        n = max(1, m["frames"])
        if kind == "predict":
            zv = m["pos_err_zero_velocity"]
            # a clip whose prediction broke down (NaN) counts as no better than zero velocity
            out[clip] = 1 - m["pos_err"] / zv if zv and m["pos_err"] is not None else 0.0
        else:
            out[clip] = acc * math.exp(-SENSITIVITY * m["failures"] / n)
    return out


def decide(track, predict, ref):
    """The value that stays, from the tracking and prediction rows: the
    tracking choice where its cross-validated gain excludes 0; else the
    prediction choice where its gain excludes 0 and the clips it is chosen
    for lose no tracking; else the reference. (Before 2026-12-21 the second
    case read the tracking choices' gain, which is 0 whenever those keep the
    reference, whatever the prediction's choice does to tracking.)"""
    if track["cv_gain_ci90"][0] > 0:
        return track["chosen_all"]
    if (predict["cv_gain_ci90"][0] > 0 and predict["tracking_gain"] >= 0
            and predict["tracking_gain_ci90"][1] >= 0):
        return predict["chosen_all"]
    return ref


def best_value(score, clips, cands, ref, exclude):
    """The candidate with the best mean score[v][clip] over the clips but
    those of `exclude`'s sequence; ties (within 1e-9) go to the reference."""
    def mean(v):
        cs = [c for c in clips
              if exclude is None or stats.sequence_of(c) != stats.sequence_of(exclude)]
        return sum(score[v][c] for c in cs) / len(cs)
    top = max(mean(v) for v in cands)
    return ref if mean(ref) >= top - 1e-9 else max(cands, key=mean)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default=os.environ.get("MOTIONTRACK_DATA",
                                                      os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data")))
    ap.add_argument("--extra", default=os.environ.get("MOTIONTRACK_EXTRA_DATA"),
                    help="also the sequences scripts/build-more-sequences.py built (e.g. ../data-extra)")
    ap.add_argument("--out", default="benchmarks/cv")
    ap.add_argument("--params", default=",".join(PARAMS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--replicates", type=int, default=1)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    # A folder's runs are reused by name, so they must all be around one
    # centre: OUT/centre.json records it, and a folder of another is refused.
    centre_file = os.path.join(args.out, "centre.json")
    if os.path.exists(centre_file):
        if json.load(open(centre_file)) != HELD:
            sys.exit(f"{args.out} was run around another centre ({centre_file}); use a new --out")
    elif glob.glob(os.path.join(args.out, "*-s[0-9]*.json")):
        sys.exit(f"{args.out} holds runs of an unrecorded centre (no centre.json); use a new --out")
    else:
        json.dump(HELD, open(centre_file, "w"), indent=1)
    names = [p for p in args.params.split(",") if p]
    for n in names:
        if n not in PARAMS:
            sys.exit(f"unknown parameter {n} (known: {', '.join(PARAMS)})")

    reps = range(max(1, args.replicates))
    jobs = [(n, v, s, r) for n in names for v in PARAMS[n][1] for s in STRIDES for r in reps]
    # The shared default runs first, alone per stride, so no two jobs write it.
    for s in STRIDES:
        for r in reps:
            run_point(args.build, args.data, args.extra, args.out, names[0], HELD[names[0]], s, r)
    with cf.ThreadPoolExecutor(args.jobs) as ex:
        paths = dict(zip(jobs, ex.map(
            lambda j: run_point(args.build, args.data, args.extra, args.out, *j), jobs)))

    def averaged_scores(n, v, s, kind):
        """A clip's score at one point, averaged over the replicates."""
        per = [clip_scores(paths[(n, v, s, r)], kind) for r in reps]
        return {c: sum(p[c] for p in per) / len(per) for c in per[0]}

    results, lines = [], []
    lines.append("| parameter | reference | candidates | chosen on all clips | LOO choices | CV gain, tracking [90 % CI] | CV gain, prediction [90 % CI] | decision |")
    lines.append("|---|---|---|---|---|---|---|---|")
    for n in names:
        flag, cands, ref, why = PARAMS[n]
        row = {"parameter": n, "reference": ref, "reference_why": why, "candidates": cands}
        cells = []
        track_score = None
        for kind in ("track", "predict"):
            # score[value][clip], averaged over strides
            score = {}
            for v in cands:
                per = [averaged_scores(n, v, s, kind) for s in STRIDES]
                score[v] = {c: sum(p[c] for p in per) / len(per) for c in per[0]}
            clips = sorted(score[ref])
            if kind == "track":
                track_score = score

            chosen_all = best_value(score, clips, cands, ref, None)
            choices = {c: best_value(score, clips, cands, ref, c) for c in clips}
            deltas = [score[choices[c]][c] - score[ref][c] for c in clips]
            mean, lo, hi = stats.bootstrap(deltas, stats.grouped(clips))
            counts = {}
            for c in clips:
                counts[str(choices[c])] = counts.get(str(choices[c]), 0) + 1
            # What this score's held-out choices do to tracking: a value chosen
            # for its prediction must not lose tracking on the clips it is chosen for.
            on_track = stats.bootstrap([track_score[choices[c]][c] - track_score[ref][c]
                                        for c in clips], stats.grouped(clips))
            row[kind] = {"chosen_all": chosen_all, "loo_choices": choices, "cv_gain": mean,
                         "cv_gain_ci90": [lo, hi], "tracking_gain": on_track[0],
                         "tracking_gain_ci90": [on_track[1], on_track[2]],
                         "in_sample": {str(v): sum(score[v].values()) / len(clips) for v in cands}}
            cells.append((chosen_all, counts, mean, lo, hi))
        decision = decide(row["track"], row["predict"], ref)
        row["decision"] = decision
        results.append(row)
        (tc, tn, tm, tl, th), (pc, pn, pm, pl, ph) = cells
        lines.append(f"| {n} | {ref} ({why}) | {', '.join(map(str, cands))} | {tc} / {pc} | "
                     f"{', '.join(f'{k}×{v}' for k, v in tn.items())} / {', '.join(f'{k}×{v}' for k, v in pn.items())} | "
                     f"{tm:+.4f} [{tl:+.4f}, {th:+.4f}] | {pm:+.4f} [{pl:+.4f}, {ph:+.4f}] | {decision} |")
    json.dump(results, open(os.path.join(args.out, "cv.json"), "w"), indent=2)
    open(os.path.join(args.out, "cv.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Is a variant's gain over the baseline more than noise? From motiontrack-eval JSON.

For every variant against the baseline, over the sequences of the file
(single-target clips; a MOT clip counts once, its per-target rows are left
out): the difference of accuracy and of failures per 100 frames, per
sequence, with a 90 % bootstrap interval over sequences (10 000 resamples,
seeded, so the figures repeat). A gain is claimed only where the interval
excludes 0. Also the ratio of predicted-centre error to zero velocity.

    scripts/eval-stats.py benchmarks/stride1.json [--baseline baseline] [--json OUT]

With --against OTHER.json, every variant of OTHER is compared instead with
the same variant of the first file (one backend against another, say): the
same test, so the spread of a change that should change nothing shows how
large the noise of the tracker's figures is.

Replicates: a run written with --replicates N holds them per clip, and is
read as N runs; or several files on either side (runs that differ only in
--jitter-seed) are averaged per clip before the bootstrap. A single run's
per-clip figures carry the tracker's own chaotic noise (a sub-pixel change
at the start can move a clip's accuracy by 0.05); averaging replicates
shrinks it, so a gain that survives is the method's, not the seed's.

    scripts/eval-stats.py run1.json run2.json ... [--against other1.json other2.json ...]

--within-clips (with replicates on both sides): the bootstrap also
resamples each clip's replicates, on each side apart, so the interval holds
the seed noise of every clip's mean as well as the choice of clips. Apart
means unpaired: for runs paired by seed it is conservative (a variant that
did not change still gets an interval around its 0). Without
it, two seed sets of one unchanged configuration differ "significantly" now
and then (benchmarks/camera-motion/width-fit/README.md).
"""
import argparse
import json
import random
import re


def sequence_of(clip):
    """The sequence a clip was cut from: UAV123's sub-sequences (uav_group1_3,
    uav_truck4_2) share their footage, so a bootstrap resamples them together."""
    return re.sub(r"_\d+$", "", clip) if clip.startswith("uav_") else clip


def grouped(names):
    """Indices of names, one list per sequence."""
    groups = {}
    for i, n in enumerate(names):
        groups.setdefault(sequence_of(n), []).append(i)
    return list(groups.values())


def bootstrap(deltas, groups=None, reps=10000, level=0.90, seed=1):
    """Percentile interval of the mean of deltas over clips, resampling
    sequences (groups: the clips' indices per sequence; default one each)."""
    rng = random.Random(seed)
    groups = groups or [[i] for i in range(len(deltas))]
    n = len(deltas)
    means = []
    for _ in range(reps):
        drawn = [i for _ in range(len(groups)) for i in groups[rng.randrange(len(groups))]]
        means.append(sum(deltas[i] for i in drawn) / len(drawn))
    means.sort()
    lo = means[int((1 - level) / 2 * reps)]
    hi = means[int((1 + level) / 2 * reps) - 1]
    return sum(deltas) / n, lo, hi


def bootstrap_within(pairs, groups=None, reps=4000, level=0.90, seed=1):
    """Percentile interval of the mean difference over clips, resampling the
    sequences and, inside each clip drawn, each side's replicates.
    pairs: per clip, (replicate values of the first side, of the second)."""
    rng = random.Random(seed)
    groups = groups or [[i] for i in range(len(pairs))]
    n = len(pairs)
    means = []
    for _ in range(reps):
        total, count = 0.0, 0
        for _ in range(len(groups)):
            for i in groups[rng.randrange(len(groups))]:
                a, b = pairs[i]
                total += sum(rng.choices(b, k=len(b))) / len(b) - sum(rng.choices(a, k=len(a))) / len(a)
                count += 1
        means.append(total / count)
    means.sort()
    lo = means[int((1 - level) / 2 * reps)]
    hi = means[int((1 + level) / 2 * reps) - 1]
    return sum(sum(b) / len(b) - sum(a) / len(a) for a, b in pairs) / n, lo, hi


def sequences(doc, variant):
    return {k: v for k, v in doc["variants"][variant]["sequences"].items() if "/id" not in k}


def replicate_docs(doc):
    """A run written with --replicates N as N documents, one a replicate
    (per-clip accuracy and failures; the rest is the first run's); a run
    without them as itself."""
    counts = {len(seq["replicates"]["accuracy"]) for var in doc["variants"].values()
              for seq in var["sequences"].values() if "replicates" in seq}
    if not counts:
        return [doc]
    out = []
    for k in range(min(counts)):
        d = json.loads(json.dumps(doc))
        for var in d["variants"].values():
            total = 0
            for seq in var["sequences"].values():
                if "replicates" not in seq:
                    continue
                r = seq.pop("replicates")
                seq["accuracy"] = r["accuracy"][k]
                seq["failures"] = r["failures"][k]
                seq["failures_per_100"] = 100.0 * r["failures"][k] / seq["frames"] if seq["frames"] else 0.0
                total += r["failures"][k]
            var["summary"]["failures"] = total
        out.append(d)
    return out


def stability(doc, variant):
    """The mean per-clip accuracy range over replicates, or None without them."""
    return doc["variants"][variant]["summary"].get("stability", {}).get("accuracy_range_mean")


def averaged(docs):
    """One document whose per-clip accuracy and failures are the replicates' means,
    and whose summary failures are their mean too."""
    if len(docs) == 1:
        return docs[0]
    out = json.loads(json.dumps(docs[0]))
    for v, var in out["variants"].items():
        if any(v not in d["variants"] for d in docs):
            continue
        for name, seq in var["sequences"].items():
            for key in ("accuracy", "failures_per_100", "failures"):
                vals = [d["variants"][v]["sequences"][name][key] for d in docs]
                seq[key] = sum(vals) / len(vals)
        for key in ("failures", "pos_err", "pos_err_zero_velocity"):
            vals = [d["variants"][v]["summary"][key] for d in docs]
            var["summary"][key] = sum(vals) / len(vals)
    return out


def verdict(mean, lo, hi, better_is_higher=True):
    if lo > 0:
        return "gain" if better_is_higher else "loss"
    if hi < 0:
        return "loss" if better_is_higher else "gain"
    return "within noise"


def compare(doc, base, variant, other=None, replicates=None):
    """variant (of other, when given) against base (of doc). replicates: the
    two sides' lists of documents, for the bootstrap within clips."""
    other = other or doc
    a, b = sequences(doc, base), sequences(other, variant)
    names = sorted(set(a) & set(b))
    if replicates:
        seqs_a = [sequences(d, base) for d in replicates[0]]
        seqs_b = [sequences(d, variant) for d in replicates[1]]

        def pairs(key):
            return [([s[n][key] for s in seqs_a], [s[n][key] for s in seqs_b]) for n in names]
        acc = bootstrap_within(pairs("accuracy"), grouped(names))
        fail = bootstrap_within(pairs("failures_per_100"), grouped(names))
    else:
        acc = bootstrap([b[n]["accuracy"] - a[n]["accuracy"] for n in names], grouped(names))
        fail = bootstrap([b[n]["failures_per_100"] - a[n]["failures_per_100"] for n in names],
                         grouped(names))
    s = other["variants"][variant]["summary"]
    zv = s["pos_err_zero_velocity"]
    range_a, range_b = stability(doc, base), stability(other, variant)
    return {
        "variant": variant, "sequences": len(names),
        "sequence_groups": len(grouped(names)),
        "accuracy_range_ratio": range_b / range_a if range_a and range_b is not None else None,
        "accuracy_delta": acc[0], "accuracy_ci90": [acc[1], acc[2]],
        "accuracy_verdict": verdict(*acc),
        "fail100_delta": fail[0], "fail100_ci90": [fail[1], fail[2]],
        "fail100_verdict": verdict(*fail, better_is_higher=False),
        "failures": s["failures"],
        "failures_baseline": doc["variants"][base]["summary"]["failures"],
        "pred_over_zero_velocity": s["pos_err"] / zv if zv else None,
    }


def presence_table(doc):
    """Per variant, pooled over the clips that have out-of-view frames: the
    tracker's "in view" against the truth's (precision, recall, F-score)."""
    rows = []
    for v, var in doc["variants"].items():
        keys = ("in_view_shown", "out_of_view_shown", "in_view_hidden", "out_of_view_hidden")
        total = dict.fromkeys(keys, 0)
        clips = 0
        for name, seq in var["sequences"].items():
            p = seq.get("presence")
            if "/id" in name or not p or p["out_of_view_shown"] + p["out_of_view_hidden"] == 0:
                continue
            clips += 1
            for k in keys:
                total[k] += p[k]
        if not clips:
            continue
        tp, fp, fn = total["in_view_shown"], total["out_of_view_shown"], total["in_view_hidden"]
        precision = tp / (tp + fp) if tp + fp else 1.0
        recall = tp / (tp + fn) if tp + fn else 1.0
        f = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        rows.append({"variant": v, "clips": clips, **total, "precision": precision,
                     "recall": recall, "f_score": f})
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("json_file", nargs="+", help="one run, or replicates of it")
    ap.add_argument("--baseline", default="baseline")
    ap.add_argument("--json", help="write the comparisons here")
    ap.add_argument("--against", nargs="+",
                    help="compare each variant of this run (or replicates) with the same one of json_file")
    ap.add_argument("--within-clips", action="store_true",
                    help="resample each clip's replicates too (needs replicates on both sides)")
    args = ap.parse_args()
    firsts = [json.load(open(f)) for f in args.json_file]
    docs = [d for f in firsts for d in replicate_docs(f)]
    doc = averaged(docs)
    for v in doc["variants"]:  # the stability figures survive the averaging
        doc["variants"][v]["summary"]["stability"] = firsts[0]["variants"][v]["summary"].get("stability", {})
    if args.against:
        other_firsts = [json.load(open(f)) for f in args.against]
        others = [d for f in other_firsts for d in replicate_docs(f)]
        other = averaged(others)
        for v in other["variants"]:
            other["variants"][v]["summary"]["stability"] = \
                other_firsts[0]["variants"][v]["summary"].get("stability", {})
        if args.within_clips and (len(docs) < 2 or len(others) < 2):
            ap.error("--within-clips needs replicates on both sides")
        reps = (docs, others) if args.within_clips else None
        rows = [compare(doc, v, v, other, reps) for v in other["variants"]
                if v in doc["variants"] and all(v in d["variants"] for d in docs + others)]
        label = "variant: second file vs first"
    else:
        if args.within_clips and len(docs) < 2:
            ap.error("--within-clips needs replicates")
        reps = (docs, docs) if args.within_clips else None
        rows = [compare(doc, args.baseline, v, None, reps) for v in doc["variants"]
                if v != args.baseline]
        label = f"variant vs {args.baseline}"
    print(f"| {label} | failures | Δ accuracy [90 % CI] | | Δ fail/100 [90 % CI] | | pred / zero-vel "
          f"| acc range / base |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = f"{r['pred_over_zero_velocity']:.3f}" if r["pred_over_zero_velocity"] else "—"
        spread = f"{r['accuracy_range_ratio']:.2f}" if r["accuracy_range_ratio"] is not None else "—"
        print(f"| {r['variant']} | {r['failures_baseline']:g} → {r['failures']:g} | "
              f"{r['accuracy_delta']:+.4f} [{r['accuracy_ci90'][0]:+.4f}, {r['accuracy_ci90'][1]:+.4f}] | "
              f"{r['accuracy_verdict']} | "
              f"{r['fail100_delta']:+.3f} [{r['fail100_ci90'][0]:+.3f}, {r['fail100_ci90'][1]:+.3f}] | "
              f"{r['fail100_verdict']} | {ratio} | {spread} |")
    presence_rows = presence_table(firsts[0])
    if presence_rows:
        print()
        print("| out-of-view frames: variant | clips | in view said right / wrong | out of view said right / wrong | precision | recall | F-score |")
        print("|---|---|---|---|---|---|---|")
        for r in presence_rows:
            print(f"| {r['variant']} | {r['clips']} | {r['in_view_shown']} / {r['in_view_hidden']} | "
                  f"{r['out_of_view_hidden']} / {r['out_of_view_shown']} | {r['precision']:.3f} | "
                  f"{r['recall']:.3f} | {r['f_score']:.3f} |")
    if args.json:
        json.dump({"comparisons": rows, "presence": presence_rows}, open(args.json, "w"), indent=2)


if __name__ == "__main__":
    main()

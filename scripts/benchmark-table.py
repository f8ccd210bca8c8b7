#!/usr/bin/env python3
"""Markdown tables from motiontrack-eval JSON files (for BENCHMARKS.md).

    scripts/benchmark-table.py benchmarks/stride1.json [--per-sequence]
"""
import json
import sys

COLUMNS = [("frames", "frames", "{}"), ("failures", "failures", "{}"),
           ("failures_per_100", "fail/100", "{:.2f}"), ("accuracy", "accuracy", "{:.3f}"),
           ("accuracy_pooled", "pooled acc", "{:.3f}"), ("id_swaps", "id swaps", "{}"),
           ("eao", "EAO", "{:.3f}"), ("pos_err", "pos_err px", "{:.2f}"),
           ("out_err", "out_err px", "{:.2f}"), ("pos_err_zero_velocity", "zero-vel px", "{:.2f}"),
           ("vel_err", "vel_err", "{:.2f}"), ("vel_cos", "vel_cos", "{:.3f}"),
           ("vel_mag", "vel_mag", "{:.2f}"), ("fps", "fps", "{:.1f}"),
           ("ms_per_target_frame", "ms/target-frame", "{:.2f}")]


ORDER = ["baseline", "asr", "md", "md+asr", "mp", "mp+asr", "md+mp", "full", "csrt", "kcf"]


def ordered(variants):
    return sorted(variants.items(), key=lambda kv: ORDER.index(kv[0]) if kv[0] in ORDER else 99)


def summary_table(doc):
    head = "| variant | " + " | ".join(c[1] for c in COLUMNS) + " |"
    rows = [head, "|" + "---|" * (len(COLUMNS) + 1)]
    for name, v in ordered(doc["variants"]):
        s = v["summary"]
        rows.append(f"| {name} | " + " | ".join(f.format(s[k]) for k, _, f in COLUMNS) + " |")
    return "\n".join(rows)


def per_sequence_table(doc, a="baseline", b="full"):
    va, vb = doc["variants"][a]["sequences"], doc["variants"][b]["sequences"]
    rows = [f"| sequence | failures {a} / {b} | accuracy {a} / {b} | zero-vel px | pos_err {b} px | out_err {b} px |",
            "|---|---|---|---|---|---|"]
    for name in va:
        if "/id" in name and "--targets" not in sys.argv:
            continue
        x, y = va[name], vb[name]
        rows.append(f"| {name} | {x['failures']} / {y['failures']} | {x['accuracy']:.3f} / {y['accuracy']:.3f} | "
                    f"{y['pos_err_zero_velocity']:.1f} | {y['pos_err']:.1f} | {y['out_err']:.1f} |")
    return "\n".join(rows)


if __name__ == "__main__":
    doc = json.load(open(sys.argv[1]))
    print(f"stride {doc['stride']}, detector {doc['detector']}\n")
    print(summary_table(doc))
    if "--per-sequence" in sys.argv:
        print()
        print(per_sequence_table(doc))

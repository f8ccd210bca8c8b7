#!/usr/bin/env python3
"""Markdown tables of motiontrack-bench --curve runs (their --json files).

  python3 scripts/capacity-table.py benchmarks/capacity/480p-fp32.json ...

Prints, for each file: the most streams in real time at each number of targets
a stream (and the targets they carry), the decoding comparison, and where the
time went in the last real-time run and the first one that was not, for each
number of targets.
"""
import json
import sys

STAGES = ["decode", "conversion", "flow", "homography", "prediction", "detection", "update",
          "publish"]


def pct(x):
    return f"{100 * x:.0f} %"


def main(files):
    print("| camera | " + " | ".join(f"{m} a stream" for m in (1, 2, 4, 8)) +
          " | decode: reader / libavcodec alone (ms a frame) |")
    print("|---|---|---|---|---|---|")
    runs = []
    for f in files:
        d = json.load(open(f))
        cells = {}
        for row in d["curve"]:
            m, n = row["targets_per_stream"], row["largest_realtime_streams"]
            cells[m] = f"{n} ({n * m} targets)"
            realtime = [r for r in row["runs"] if r["realtime"]]
            failed = [r for r in row["runs"] if not r["realtime"]]
            if realtime:
                runs.append((d["camera"], realtime[-1]))
            if failed:
                runs.append((d["camera"], failed[0]))
        dec = d.get("decode", {})
        decode = (f"{dec['reader_ms']:.2f} / {dec['reference_ms']:.2f} = {dec['ratio']:.2f}× "
                  f"(conversion {dec['reader_conversion_ms']:.2f})" if dec else "—")
        print(f"| {d['camera']} | " + " | ".join(cells.get(m, "—") for m in (1, 2, 4, 8)) +
              f" | {decode} |")
    print()
    print("| camera | N × M | real time | drops | CPU (cores) | capture ms a frame | " +
          " | ".join(STAGES) + " | RTSP server (cores) |")
    print("|---|---|---|---|---|---|" + "---|" * len(STAGES) + "---|")
    for camera, r in runs:
        share = r.get("cpu_share", {})
        print(f"| {camera} | {r['streams']} × {r['targets_per_stream']} | "
              f"{'yes' if r['realtime'] else 'no'} | {r['dropped']} | {r['cpu_cores']:.2f} | "
              f"{r.get('capture_cpu_ms_per_frame', 0):.2f} | " +
              " | ".join(pct(share.get(s, 0)) for s in STAGES) +
              f" | {r.get('rtsp_server_cores', 0):.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

#!/usr/bin/env python3
"""The web benchmark's results (benchmark.mjs JSON files) as Markdown tables."""
import json
import sys


def fmt(v, digits=1):
    return "–" if v is None else f"{v:.{digits}f}"


for path in sys.argv[1:]:
    r = json.load(open(path))
    b = r["browser"]
    print(f"\n### {r['source']}, {r['targets']} targets ({r['detector']}), preview "
          f"{r['preview']['width']}x{r['preview']['height']} at {r['preview']['fps']} fps\n")
    print(f"Capture-to-browser (drawn in headless chromium, {b['pictures']} pictures in {b['seconds']} s, "
          f"{fmt(b['drawn_fps'])} drawn/s): p50 {fmt(b['latency_ms_p50'])} ms, p99 {fmt(b['latency_ms_p99'])} ms, "
          f"max {fmt(b['latency_ms_max'])} ms; pipeline {fmt(b['pipeline_fps'])} fps meanwhile." +
          (f" Legs (p50): capture → picture written {fmt(b['leg_ms_p50']['server'])} ms, → gateway "
           f"{fmt(b['leg_ms_p50']['dds'])} ms, → drawn {fmt(b['leg_ms_p50']['gateway_to_drawn'])} ms."
           if 'leg_ms_p50' in b else "") + "\n")
    print("| viewers | pipeline fps | vs 0 viewers | gateway CPU % | per viewer % | server CPU % | "
          "viewers' own CPU % | pictures/s per viewer (min) | receive p50 / p99 ms | MB/s out |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for v in r["viewers"]:
        per = v.get("gateway_cpu_percent_per_viewer")
        print(f"| {v['viewers']} | {fmt(v['pipeline_fps'], 2)} | {fmt(100 * v['fps_ratio'], 1)} % | "
              f"{fmt(v['gateway_cpu_percent'])} | {fmt(per, 2) if per is not None else '–'} | "
              f"{fmt(v['server_cpu_percent'])} | {fmt(v['load_cpu_percent'])} | "
              f"{fmt(v['pictures_per_viewer_fps_min'])} | "
              f"{fmt(v['receive_latency_ms_p50'])} / {fmt(v['receive_latency_ms_p99'])} | "
              f"{fmt(v['megabytes_per_s'], 2)} |")

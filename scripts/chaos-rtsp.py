#!/usr/bin/python3
"""Chaos run: RTSP cameras that die and come back, 127.0.0.1 only.

The real server (build/server/motiontrack-server, its default detector)
tracks 3 RTSP streams, each from GStreamer's RTSP server
(scripts/rtsp_server.py) playing a clip of the developer set forwards
and backwards (so the target never jumps), and 1 synthetic stream paced at
25 fps. Each RTSP server is killed (SIGKILL, as a camera losing power) at
random intervals and restarted after a random pause where its footage would
be by then, KILLS times in all, from three threads at once. Measured from
the server's own log and its final status lines:

  - crashes: the server's exit status (0 after SIGTERM at the end), and the
    time it took to stop (a stuck thread shows as a stop that never ends);
  - per RTSP stream: kills, the reconnects the server counted, and the time
    from each kill to the stream's next "live" line (median and max);
  - track ids: every RTSP stream keeps its one target's id through every
    reconnect (any "track ... ended" line of an RTSP stream is a lost id);
  - the synthetic stream: frames dropped (must be 0) and processed.

Writes the figures as JSON (--out) and prints them; exits 1 when a check
fails. Needs the clips (MOTIONTRACK_DATA or ../shared/data) and the build.
  scripts/chaos-rtsp.py [--build build] [--kills 200] [--out FILE] [--seed N]
"""
import argparse
import json
import os
import random
import shutil
import re
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLIPS = ["vot_car1", "vot_book", "otb_crossing"]  # the first three of 640x480 or less, not tuned
FPS = 25


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def data_dir(arg):
    for d in (arg, os.environ.get("MOTIONTRACK_DATA"), os.path.join(ROOT, "..", "shared", "data")):
        if d and os.path.isdir(os.path.join(d, "sequences")):
            return d
    sys.exit("chaos-rtsp: no clips (set MOTIONTRACK_DATA or --data; ../shared/data is the default)")


def ping_pong(clip_dir, out_dir):
    """1..N then N-1..2 as symlinks 00000001.jpg...: a loop without a jump."""
    frames = sorted(f for f in os.listdir(clip_dir) if f.endswith(".jpg"))
    order = frames + frames[-2:0:-1]
    os.makedirs(out_dir)
    for i, f in enumerate(order):
        os.symlink(os.path.join(clip_dir, f), os.path.join(out_dir, "%08d.jpg" % (i + 1)))
    return len(order)


def first_box(clip_dir):
    with open(os.path.join(clip_dir, "groundtruth.txt")) as f:
        v = [float(x) for x in f.readline().replace("\t", ",").split(",")]
    if len(v) == 4:
        return v
    xs, ys = v[0::2], v[1::2]  # a VOT polygon: its bounding box
    return [min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)]


class Camera:
    """One RTSP server process, started where the footage would be by now."""

    def __init__(self, images, frames, port, t0):
        self.images, self.frames, self.port, self.t0 = images, frames, port, t0
        self.proc = None

    def start(self):
        first = int((time.monotonic() - self.t0) * FPS) % self.frames + 1
        self.proc = subprocess.Popen(
            ["/usr/bin/python3", os.path.join(ROOT, "scripts", "rtsp_server.py"),
             "--port", str(self.port), "--images", self.images, "--fps", str(FPS), "--loop",
             "--start", str(first)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        if self.proc.stdout.readline().strip() != "ready":
            raise RuntimeError("rtsp_server on port %d did not start" % self.port)

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)


class ServerLog:
    """The server's output, line by line, each with its arrival time."""

    def __init__(self, proc, path):
        self.lines, self.cv = [], threading.Condition()
        self.file = open(path, "w")
        threading.Thread(target=self._read, args=(proc,), daemon=True).start()

    def _read(self, proc):
        for line in proc.stdout:
            with self.cv:
                self.lines.append((time.monotonic(), line.rstrip("\n")))
                self.file.write(line)
                self.cv.notify_all()

    def wait_for(self, pattern, after, timeout):
        """The time of the first line matching pattern that arrived after `after`."""
        rx = re.compile(pattern)
        until = time.monotonic() + timeout
        with self.cv:
            while True:
                for t, line in self.lines:
                    if t > after and rx.search(line):
                        return t
                left = until - time.monotonic()
                if left <= 0:
                    return None
                self.cv.wait(left)

    def matching(self, pattern):
        rx = re.compile(pattern)
        with self.cv:
            return [line for _, line in self.lines if rx.search(line)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--data")
    ap.add_argument("--kills", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="write the figures here (JSON)")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    data = data_dir(args.data)
    work = tempfile.mkdtemp(prefix="motiontrack-chaos-")
    # A copy: a rebuild during the run must not change the program under test.
    server_bin = os.path.join(work, "motiontrack-server")
    shutil.copy2(os.path.join(args.build, "server", "motiontrack-server"), server_bin)
    t0 = time.monotonic()

    cameras, streams = [], []
    for i, clip in enumerate(CLIPS):
        clip_dir = os.path.join(data, "sequences", clip)
        images = os.path.join(work, clip)
        cam = Camera(images, ping_pong(clip_dir, images), free_port(), t0)
        cameras.append(cam)
        x, y, w, h = first_box(clip_dir)
        streams.append(
            "  - id: cam%d\n    uri: rtsp://127.0.0.1:%d/stream\n    targets:\n"
            "      - box: [%.1f, %.1f, %.1f, %.1f]\n        label: %s\n"
            % (i, cam.port, x, y, w, h, clip))
    streams.append("  - id: synthetic\n    uri: synthetic\n    loop: true\n")
    metrics_port = free_port()
    config = os.path.join(work, "chaos.yaml")
    with open(config, "w") as f:
        f.write("server:\n  log_interval_s: 0\n  exit_when_done: false\n"
                "metrics:\n  port: %d\n"
                "dds:\n  config: %s\n  domain: 77\n"
                "streams:\n%s" % (metrics_port,
                                  os.path.join(ROOT, "configs", "cyclonedds-loopback.xml"),
                                  "".join(streams)))
    for cam in cameras:
        cam.start()
    server = subprocess.Popen([server_bin, "--config", config], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    log = ServerLog(server, os.path.join(work, "server.log"))
    for i in range(len(cameras)):
        if log.wait_for(r"stream cam%d: live" % i, 0, 60) is None:
            sys.exit("chaos-rtsp: cam%d never went live (log %s)" % (i, log.file.name))

    # KILLS split over the cameras, each killed by its own thread.
    per_camera = [args.kills // len(cameras) + (1 if i < args.kills % len(cameras) else 0)
                  for i in range(len(cameras))]
    results = [{"kills": 0, "reconnect_s": [], "not_back": 0} for _ in cameras]
    seeds = [rng.randrange(1 << 30) for _ in cameras]

    def chaos(i):
        r = random.Random(seeds[i])
        cam, res = cameras[i], results[i]
        for _ in range(per_camera[i]):
            time.sleep(r.uniform(1.5, 4.0))  # live for a while
            killed = time.monotonic()
            cam.kill()
            res["kills"] += 1
            time.sleep(r.uniform(0.2, 1.0))  # the camera is dark
            cam.start()
            back = log.wait_for(r"stream cam%d: live" % i, killed, 60)
            if back is None:
                res["not_back"] += 1
            else:
                res["reconnect_s"].append(back - killed)

    threads = [threading.Thread(target=chaos, args=(i,)) for i in range(len(cameras))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    time.sleep(3)  # the last reconnects settle and track again
    stop_sent = time.monotonic()
    server.send_signal(signal.SIGTERM)
    try:
        code = server.wait(30)
    except subprocess.TimeoutExpired:
        code = None  # stuck: the figures below say so
        server.kill()
        server.wait()
    stop_s = time.monotonic() - stop_sent
    for cam in cameras:
        cam.stop()
    time.sleep(0.2)

    def final(stream):
        lines = log.matching(r"final: stream %s: " % stream)
        if not lines:
            return {}
        m = re.search(r"(\d+) processed, (\d+) dropped, (\d+) skipped, (\d+) reconnects", lines[0])
        return dict(zip(["processed", "dropped", "skipped", "reconnects"],
                        [int(g) for g in m.groups()])) if m else {}

    report = {"date": time.strftime("%Y-%m-%dT%H:%MZ", time.gmtime()), "seed": args.seed,
              "clips": CLIPS, "kills": sum(r["kills"] for r in results),
              "server_exit_code": code, "stop_s": round(stop_s, 2),
              "duration_s": round(time.monotonic() - t0, 1), "streams": {}}
    ok = code == 0
    for i, res in enumerate(results):
        f = final("cam%d" % i)
        ended = log.matching(r"stream cam%d: track \d+ ended" % i)
        rs = sorted(res["reconnect_s"])
        entry = {"clip": CLIPS[i], "kills": res["kills"], "reconnects": f.get("reconnects"),
                 "not_back_within_60s": res["not_back"],
                 "reconnect_s_median": round(statistics.median(rs), 2) if rs else None,
                 "reconnect_s_max": round(rs[-1], 2) if rs else None,
                 "track_ids_lost": len(ended), "processed": f.get("processed")}
        report["streams"]["cam%d" % i] = entry
        ok = ok and res["not_back"] == 0 and f.get("reconnects") == res["kills"]
        ok = ok and len(ended) == 0
    syn = final("synthetic")
    report["streams"]["synthetic"] = syn
    ok = ok and syn.get("dropped") == 0 and syn.get("processed", 0) > 0
    report["passed"] = ok
    report["log"] = log.file.name
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

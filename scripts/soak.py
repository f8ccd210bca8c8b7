#!/usr/bin/python3
"""Soak run: clients and viewers that come and go, for a long time.

The real server (a looping synthetic stream at 25 fps, its default detector)
and the real web gateway, on 127.0.0.1 and a DDS domain of their own. Every
second, for MINUTES minutes:
  - a `motiontrack-client watch` joins and stays 10-30 s (about 20 at a time);
  - a `motiontrack-web-load` process opens 2 WebSocket viewers for 3 s;
  - a command: a target added (alternately over DDS with motiontrack-client
    and over the gateway's HTTP API), removed again a second later, and the
    gateway's /api/streams read.
Measured:
  - the resident memory (VmRSS) of the server and the gateway every 10 s;
    the growth from the end of the first minute to the end must be < 5 MB
    for each; with it the heap each holds and the freed heap its
    allocator keeps (the server's /metrics, the gateway's /api/gateway), so
    that a leak (in use grows) is told from memory kept for reuse;
  - each watching client's CPU from 2 s after its start (its start-up, DDS
    discovery and library loading, left out) to just before it is told to
    stop (8-28 s, so that the 10 ms clock tick is < 0.2 % of it): < 2 % of
    a core each (median and max reported);
  - every command answered; both programs exit 0 on SIGTERM at the end.
Writes the figures as JSON (--out); exits 1 when a check fails.
  scripts/soak.py [--build build] [--minutes 30] [--out FILE]
"""
import argparse
import json
import os
import random
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOMAIN = 79
TICK = os.sysconf("SC_CLK_TCK")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_kib(pid, field="VmRSS"):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return None


def rss_parts_kib(pid):
    """Anonymous memory (heap, stacks) and file pages (code as it is first run)."""
    return [rss_kib(pid, "RssAnon"), rss_kib(pid, "RssFile")]


def cpu_s(pid):
    try:
        with open("/proc/%d/stat" % pid) as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICK  # utime + stime
    except (FileNotFoundError, ProcessLookupError):
        return None


def http(method, url, body=None):
    req = urllib.request.Request(url, method=method, data=body and json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read() or b"{}")
    except urllib.error.HTTPError as e:
        return e.code, {}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--minutes", type=float, default=30)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    work = tempfile.mkdtemp(prefix="motiontrack-soak-")
    # The programs are copied first: a rebuild during the run must not
    # change (or briefly remove) what it starts every second.
    b = os.path.join(work, "bin")
    for sub in ("server", "client", "web", "tools"):
        os.makedirs(os.path.join(b, sub))
    for rel in ("server/motiontrack-server", "client/motiontrack-client", "web/motiontrack-web",
                "tools/motiontrack-web-load"):
        shutil.copy2(os.path.join(args.build, rel), os.path.join(b, rel))
    dds_xml = os.path.join(ROOT, "configs", "cyclonedds-loopback.xml")
    env = dict(os.environ, CYCLONEDDS_URI="file://" + dds_xml)
    config = os.path.join(work, "soak.yaml")
    with open(config, "w") as f:
        f.write("server:\n  log_interval_s: 60\n  exit_when_done: false\n"
                "metrics:\n  port: 0\n"
                "dds:\n  domain: %d\n"
                "streams:\n  - id: soak\n    uri: synthetic\n    loop: true\n" % DOMAIN)
    server_log = open(os.path.join(work, "server.log"), "w")
    server = subprocess.Popen([os.path.join(b, "server", "motiontrack-server"), "--config", config],
                              stdout=server_log, stderr=subprocess.STDOUT, env=env)
    web_port = free_port()
    web_log = open(os.path.join(work, "web.log"), "w")
    gateway = subprocess.Popen([os.path.join(b, "web", "motiontrack-web"), "--port", str(web_port),
                                "--domain", str(DOMAIN)], stdout=web_log,
                               stderr=subprocess.STDOUT, env=env, cwd=ROOT)
    api = "http://127.0.0.1:%d/api" % web_port
    for _ in range(300):
        try:
            if any(s.get("id") == "soak" and s.get("state") == "live"
                   for s in http("GET", api + "/streams")[1].get("streams", [])):
                break
        except OSError:
            pass
        time.sleep(0.1)
    else:
        sys.exit("soak: the stream never showed live on the gateway (logs in %s)" % work)
    server_log.flush()
    with open(os.path.join(work, "server.log")) as f:
        found = re.search(r"metrics: (http://127\.0\.0\.1:\d+/metrics)", f.read())
    metrics_url = found.group(1) if found else None

    def heap_mb():
        """(server in use, server kept, gateway in use, gateway kept) in MB (10^6 bytes)."""
        out = [None] * 4
        try:
            if metrics_url:
                with urllib.request.urlopen(metrics_url, timeout=10) as r:
                    text = r.read().decode()
                for i, name in ((0, "motiontrack_heap_in_use_bytes"),
                                (1, "motiontrack_heap_free_kept_bytes")):
                    m = re.search(r"^%s (\d+)$" % name, text, re.M)
                    out[i] = m and round(int(m.group(1)) / 1e6, 2)
            g = http("GET", api + "/gateway")[1]
            out[2] = round(g.get("heap_in_use_bytes", 0) / 1e6, 2)
            out[3] = round(g.get("heap_free_kept_bytes", 0) / 1e6, 2)
        except OSError:
            pass
        return out

    client = [os.path.join(b, "client", "motiontrack-client"), "--domain", str(DOMAIN)]
    watchers = []  # (proc, start, stop_at, (time, cpu) at 2 s)
    watcher_cpu = []  # % of a core, per finished watcher
    watcher_minute = []  # the minute of the run it left in
    viewers = []
    commands = {"sent": 0, "answered": 0, "refused": []}
    rss = {"server": [], "gateway": []}  # (minute, KiB)
    rss_parts = {"server": [], "gateway": []}  # [minute, RssAnon KiB, RssFile KiB]
    heap = []  # (minute, server in use, server kept, gateway in use, gateway kept), MB
    pending_remove = None
    t0 = time.monotonic()
    end = t0 + args.minutes * 60
    next_rss = t0
    tick = 0

    def command(kind, argv=None, method=None, url=None, body=None):
        commands["sent"] += 1
        if argv is not None:
            r = subprocess.run(client + argv, capture_output=True, text=True, env=env, timeout=30)
            ok, out = r.returncode == 0, r.stdout
        else:
            status, reply = http(method, url, body)
            ok, out = status in (200, 201), reply
        if ok:
            commands["answered"] += 1
        else:
            commands["refused"].append("%s: %s" % (kind, str(out)[:200]))
        return out

    while time.monotonic() < end:
        now = time.monotonic()
        if now >= next_rss:
            minute = (now - t0) / 60
            rss["server"].append((round(minute, 2), rss_kib(server.pid)))
            rss["gateway"].append((round(minute, 2), rss_kib(gateway.pid)))
            for name, proc in (("server", server), ("gateway", gateway)):
                rss_parts[name].append([round(minute, 2)] + rss_parts_kib(proc.pid))
            heap.append([round(minute, 2)] + heap_mb())
            next_rss += 10
        # A watcher joins; those whose time is up leave (their CPU measured first).
        p = subprocess.Popen(client + ["watch", "soak"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, env=env)
        watchers.append([p, now, now + rng.uniform(10, 30), None])
        for w in watchers:
            if w[3] is None and now - w[1] >= 2:
                w[3] = (now, cpu_s(w[0].pid))
        for w in [w for w in watchers if now >= w[2]]:
            c = cpu_s(w[0].pid)
            if w[3] and w[3][1] is not None and c is not None and now > w[3][0]:
                watcher_cpu.append(100 * (c - w[3][1]) / (now - w[3][0]))
                watcher_minute.append(int((now - t0) // 60))
            # SIGTERM: a background shell starts its jobs with SIGINT ignored.
            w[0].send_signal(signal.SIGTERM)
            w[0].wait(10)
            watchers.remove(w)
        # Viewers for 3 s.
        viewers.append(subprocess.Popen(
            [os.path.join(b, "tools", "motiontrack-web-load"), "--port", str(web_port), "--stream",
             "soak", "-n", "2", "--seconds", "2", "--warmup", "1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        for v in [v for v in viewers if v.poll() is not None]:
            viewers.remove(v)
        # A command: add (DDS or HTTP, alternately), then remove it on the next tick.
        if pending_remove is None:
            box = [rng.randint(50, 500), rng.randint(50, 350), 40, 40]
            if tick % 4 == 0:
                out = command("add over HTTP", method="POST", url=api + "/streams/soak/targets",
                              body={"x": box[0], "y": box[1], "w": box[2], "h": box[3]})
                pending_remove = ("http", out.get("track_id") if isinstance(out, dict) else None)
            else:
                out = command("add over DDS", argv=["add", "soak", ",".join(map(str, box))])
                digits = [int(t) for t in str(out).replace(":", " ").split() if t.isdigit()]
                pending_remove = ("dds", digits[-1] if digits else None)
        else:
            how, tid = pending_remove
            if tid is not None:
                if how == "http":
                    command("remove over HTTP", method="DELETE",
                            url=api + "/streams/soak/targets/%d" % tid)
                else:
                    command("remove over DDS", argv=["remove", "soak", str(tid)])
            pending_remove = None
        command("list over HTTP", method="GET", url=api + "/streams")
        tick += 1
        time.sleep(max(0.0, t0 + tick - time.monotonic()))

    for w in watchers:
        w[0].send_signal(signal.SIGTERM)
        w[0].wait(10)
    for v in viewers:
        v.wait(30)
    rss["server"].append((round((time.monotonic() - t0) / 60, 2), rss_kib(server.pid)))
    rss["gateway"].append((round((time.monotonic() - t0) / 60, 2), rss_kib(gateway.pid)))
    heap.append([round((time.monotonic() - t0) / 60, 2)] + heap_mb())
    codes = {}
    for name, p in (("gateway", gateway), ("server", server)):
        p.send_signal(signal.SIGTERM)
        try:
            codes[name] = p.wait(30)
        except subprocess.TimeoutExpired:
            codes[name] = None
            p.kill()

    def growth(series):
        after_first = [k for m, k in series if m >= 1]
        return round((after_first[-1] - after_first[0]) * 1024 / 1e6, 2) if len(after_first) > 1 else None

    def heap_growth(column):
        after_first = [h[column] for h in heap if h[0] >= 1 and h[column] is not None]
        return round(after_first[-1] - after_first[0], 2) if len(after_first) > 1 else None

    report = {"date": time.strftime("%Y-%m-%dT%H:%MZ", time.gmtime()),
              "minutes": args.minutes, "ticks": tick,
              "exit_codes": codes, "commands": {**commands, "refused": commands["refused"][:10],
                                                "refused_count": len(commands["refused"])},
              "rss_growth_mb_after_first_minute": {k: growth(v) for k, v in rss.items()},
              "rss_kib": rss,
              # [minute, RssAnon, RssFile]: what the resident growth is made of
              "rss_anon_file_kib": rss_parts,
              "heap_growth_mb_after_first_minute": {
                  "server_in_use": heap_growth(1), "server_free_kept": heap_growth(2),
                  "gateway_in_use": heap_growth(3), "gateway_free_kept": heap_growth(4)},
              "heap_mb": heap,
              "watchers_measured": len(watcher_cpu),
              "watcher_cpu_percent_median": round(statistics.median(watcher_cpu), 2)
              if watcher_cpu else None,
              "watcher_cpu_percent_max": round(max(watcher_cpu), 2) if watcher_cpu else None,
              # per minute of the run, so that a peak can be set against what else ran then
              "watcher_cpu_percent_max_by_minute": [
                  round(max([c for c, m in zip(watcher_cpu, watcher_minute) if m == minute],
                            default=0), 2) for minute in range(int(args.minutes) + 1)],
              "logs": work}
    g = report["rss_growth_mb_after_first_minute"]
    report["passed"] = (codes == {"gateway": 0, "server": 0} and not commands["refused"]
                        and all(v is not None and v < 5 for v in g.values())
                        and watcher_cpu and max(watcher_cpu) < 2)
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    return 0 if report["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())

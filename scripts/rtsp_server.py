#!/usr/bin/python3
"""A real RTSP server for the tests and benchmarks: GStreamer's gst-rtsp-server on 127.0.0.1.

Streams, at rtsp://127.0.0.1:PORT/stream, either an H.264 encoding of an
image sequence (--images: a folder of 00000001.jpg, 00000002.jpg, ...) at a
fixed frame rate, or (--file) an H.264 MP4 as it is, paced by its own
timestamps and not encoded again, so that serving many streams costs the
machine little beside what it serves them to. Each client gets its own
pipeline from the start, so a reconnecting client starts again; --loop
repeats an image sequence forever. Prints "ready" on stdout once it is
listening, and stops on SIGTERM/SIGINT.
"""
import argparse
import os
import signal
import sys

import gi

gi.require_version("Gst", "1.0")
gi.require_version("GstRtspServer", "1.0")
from gi.repository import GLib, Gst, GstRtspServer  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    source = ap.add_mutually_exclusive_group(required=True)
    source.add_argument("--images", help="folder of 00000001.jpg ...")
    source.add_argument("--file", help="an H.264 MP4, served without encoding it again")
    ap.add_argument("--fps", type=int, default=25)
    ap.add_argument("--loop", action="store_true")
    ap.add_argument("--start", type=int, default=1, help="first image number (a restarted camera)")
    args = ap.parse_args()

    if args.file:
        if not os.path.isfile(args.file):
            sys.exit(f"rtsp_server: no {args.file}")
        launch = (
            f'( filesrc location="{os.path.abspath(args.file)}" ! qtdemux ! h264parse ! '
            f"rtph264pay name=pay0 pt=96 config-interval=1 )"
        )
    else:
        pattern = os.path.join(os.path.abspath(args.images), "%08d.jpg")
        if not os.path.exists(pattern % args.start):
            sys.exit(f"rtsp_server: no {pattern % args.start}")
        # One key frame a second so that a client joining late decodes at once;
        # zerolatency: no B-frames and no lookahead, as a camera would encode.
        launch = (
            f'( multifilesrc location="{pattern}" index={args.start} loop={str(args.loop).lower()} '
            f'caps="image/jpeg,framerate={args.fps}/1" ! jpegdec ! videoconvert ! '
            f"video/x-raw,format=I420 ! x264enc tune=zerolatency speed-preset=ultrafast "
            f"key-int-max={args.fps} bitrate=4000 ! rtph264pay name=pay0 pt=96 config-interval=1 )"
        )
    Gst.init(None)
    server = GstRtspServer.RTSPServer()
    server.set_address("127.0.0.1")
    server.set_service(str(args.port))
    factory = GstRtspServer.RTSPMediaFactory()
    factory.set_launch(launch)
    factory.set_shared(False)
    server.get_mount_points().add_factory("/stream", factory)
    if server.attach(None) == 0:
        sys.exit(f"rtsp_server: cannot listen on 127.0.0.1:{args.port}")
    loop = GLib.MainLoop()
    for s in (signal.SIGTERM, signal.SIGINT):
        GLib.unix_signal_add(GLib.PRIORITY_DEFAULT, s, loop.quit)
    print("ready", flush=True)
    loop.run()


if __name__ == "__main__":
    main()

#!/usr/bin/env bash
# Installs every Debian package that MotionTrack's build and tests need.
# Idempotent: packages already present are left alone, and apt-get update
# runs only when something is missing. Needs root (or sudo).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libopencv-dev libopencv-contrib-dev   # OpenCV 4.6 core, DNN, video, tracking (CSRT/KCF), SIFT
  libeigen3-dev                         # Kalman filter state and covariance
  nlohmann-json3-dev                    # evaluator JSON output
  libcli11-dev                          # command-line parsing
  libspdlog-dev                         # logging
  libyaml-cpp-dev                       # configuration files
  libgtest-dev libgmock-dev             # unit tests through ctest
  clang libclang-rt-14-dev              # libFuzzer and the sanitizers for scripts/fuzz.sh
  libbenchmark-dev                      # micro-benchmarks
  libxnnpack-dev libpthreadpool-dev    # XNNPACK: the fast CPU backend of the NanoTrack detector
  libconcurrentqueue-dev                # moodycamel MPMC queue: the detection worker pool
  libcivetweb-dev                       # HTTP for /metrics (and the web gateway)
  libssl-dev                            # SHA-256 of the shipped models (their test)
  cyclonedds-dev cyclonedds-tools       # Eclipse Cyclone DDS (C API, idlc; ddsperf for the benchmark)
  fastddsgen                            # a second vendor's IDL generator: the IDL's portability test
  # Files and RTSP decoded by FFmpeg's libraries directly (one decoder thread
  # per stream: pipeline/live/sources/ffmpeg_video.h).
  libavformat-dev libavcodec-dev libswscale-dev libavutil-dev
  # Video decode through OpenCV's FFmpeg and GStreamer backends, and a real
  # RTSP server (GStreamer's, driven from Python) for the RTSP tests.
  gstreamer1.0-tools gstreamer1.0-plugins-base gstreamer1.0-plugins-good
  gstreamer1.0-plugins-bad gstreamer1.0-plugins-ugly gstreamer1.0-libav
  gir1.2-gst-rtsp-server-1.0 python3-gi
  iproute2                              # network namespaces: the lab of hosts (scripts/netlab.sh)
  openssl                               # DDS Security: the CAs, certificates and signed documents
  chromium                              # the web page's tests, headless (never a downloaded browser)
  python3-opencv                        # build-more-sequences.py --check-images draws the boxes
)
# Node.js runs the browser tests (playwright-core drives chromium); the
# machine's own is used when there is one.
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
  packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages already installed"
else
  sudo_cmd=()
  if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi
  echo "install-deps: installing ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# playwright-core for the browser tests, at the version web/package-lock.json
# pins (from the npm registry; it downloads no browser).
cd "$(dirname "$0")/.."
if [[ ! -d web/node_modules/playwright-core ]]; then
  echo "install-deps: npm ci in web/ (playwright-core)"
  npm ci --prefix web --no-audit --no-fund --loglevel=error
fi

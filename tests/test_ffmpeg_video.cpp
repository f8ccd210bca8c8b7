// FfmpegVideo (pipeline/live/sources/ffmpeg_video.h): files read by FFmpeg's
// libraries directly give OpenCV's frames bit for bit, each frame comes out
// with its own packet (no frames held back by decoder threads), and what is
// not a readable video is refused with its name.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "pipeline/common/buffer_pool.h"
#include "pipeline/live/sources/ffmpeg_video.h"

extern "C" {
#include <libavformat/avformat.h>
#include <libavutil/display.h>
}
#include "pipeline/scene/synthetic_scene.h"
#include "tests/test_support.h"

namespace {

using namespace motiontrack;
namespace fs = std::filesystem;

// The synthetic scene written by OpenCV's FFmpeg writer (x264 with its
// default B-frames for avc1), at a size of the caller's.
std::string write_clip(const std::string& name, int fourcc, cv::Size size, int frames) {
  const std::string file = test::scratch(name);
  SyntheticSceneParams sp;
  sp.frames = frames;
  sp.width = size.width;
  sp.height = size.height;
  const SyntheticScene scene(sp);
  cv::VideoWriter w(file, cv::CAP_FFMPEG, fourcc, 25, size);
  if (!w.isOpened())
    return "";
  for (int i = 0; i < frames; ++i)
    w.write(scene.frame(i));
  return file;
}

std::vector<cv::Mat> frames_by_opencv(const std::string& file) {
  cv::VideoCapture cap(file, cv::CAP_FFMPEG);
  std::vector<cv::Mat> out;
  cv::Mat f;
  while (cap.read(f))
    out.push_back(f.clone());
  return out;
}

FfmpegVideoOptions file_options(const std::string& file) {
  FfmpegVideoOptions o;
  o.uri = file;
  return o;
}

// A TCP socket listening on 127.0.0.1 (a port of the kernel's choice) that
// never accepts: connections complete in its backlog and get no answer.
struct SilentListener {
  int fd = -1;
  int port = 0;
  SilentListener() {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(fd, 4) != 0 || ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
      return;
    port = ntohs(a.sin_port);
  }
  ~SilentListener() {
    if (fd >= 0)
      ::close(fd);
  }
};

struct Clip {
  const char* name;
  int fourcc;
  cv::Size size;
};

class FfmpegVideoOn : public testing::TestWithParam<Clip> {};

// 362 wide: BGR rows of 1086 bytes, not a multiple of 16 (the padded path).
INSTANTIATE_TEST_SUITE_P(
    Clips, FfmpegVideoOn,
    testing::Values(
        Clip{"h264_640x480.mp4", cv::VideoWriter::fourcc('a', 'v', 'c', '1'), {640, 480}},
        Clip{"h264_362x242.mp4", cv::VideoWriter::fourcc('a', 'v', 'c', '1'), {362, 242}},
        Clip{"mjpg_320x240.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), {320, 240}}),
    [](const auto& info) {
      std::string n = info.param.name;
      for (char& c : n)
        if (!std::isalnum(static_cast<unsigned char>(c)))
          c = '_';
      return n;
    });

TEST_P(FfmpegVideoOn, GivesOpenCvsFramesBitForBit) {
  const Clip c = GetParam();
  const std::string file = write_clip(c.name, c.fourcc, c.size, 30);
  if (file.empty())
    GTEST_SKIP() << "OpenCV cannot write " << c.name << " here";
  const std::vector<cv::Mat> expected = frames_by_opencv(file);
  ASSERT_EQ(expected.size(), 30u);

  FfmpegVideo video;
  std::string error;
  ASSERT_TRUE(video.open(file_options(file), error)) << error;
  EXPECT_EQ(video.size(), c.size);
  EXPECT_DOUBLE_EQ(video.fps(), 25.0);
  // Read into a frame of the capture's pool (kSlack bytes to spare), in a
  // block whose bytes past that slack are a sentinel: whether converted in
  // place or copied, nothing is written past the slack.
  cv::Mat block(c.size.height + 8, c.size.width, CV_8UC3, cv::Scalar::all(0xA5));
  cv::Mat f = block.rowRange(0, c.size.height);
  const size_t slack = BufferPool::kSlack;
  uchar* const frame_end = f.data + f.total() * f.elemSize();
  const cv::Mat sentinel(1, int(block.data + block.total() * block.elemSize() - frame_end - slack),
                         CV_8UC1, frame_end + slack);
  for (size_t i = 0; i < expected.size(); ++i) {
    ASSERT_EQ(video.read(f, error), VideoRead::Frame) << "frame " << i << ": " << error;
    ASSERT_EQ(f.data, block.data) << "the frame was not read into the buffer given";
    ASSERT_EQ(f.size(), expected[i].size());
    ASSERT_EQ(f.type(), CV_8UC3);
    EXPECT_EQ(cv::norm(f, expected[i], cv::NORM_INF), 0.0) << "frame " << i;
    ASSERT_EQ(cv::countNonZero(sentinel != 0xA5), 0) << "written past the slack, frame " << i;
  }
  EXPECT_EQ(video.read(f, error), VideoRead::End);
  EXPECT_EQ(video.frames(), 30);

  // Again from the start: the first frame once more.
  ASSERT_TRUE(video.rewind());
  ASSERT_EQ(video.read(f, error), VideoRead::Frame) << error;
  EXPECT_EQ(cv::norm(f, expected[0], cv::NORM_INF), 0.0);
}

// A camera's H.264 (no B-frames, as tune=zerolatency encodes, and as the
// RTSP test server sends): every frame is handed out once its own packet is
// in, none waits for a later one.
TEST(FfmpegVideo, HandsEachFrameOutWithItsOwnPacket) {
  const std::string file = test::scratch("zerolatency.mp4");
  const std::string cmd = "gst-launch-1.0 -q videotestsrc num-buffers=40 pattern=ball ! "
                          "video/x-raw,width=320,height=240,framerate=25/1 ! "
                          "x264enc tune=zerolatency speed-preset=ultrafast ! mp4mux ! filesink "
                          "location=" +
                          file + " > /dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0 || !fs::exists(file))
    GTEST_SKIP() << "no gst-launch-1.0 with x264enc (gstreamer1.0-plugins-ugly) here";
  FfmpegVideo video;
  std::string error;
  ASSERT_TRUE(video.open(file_options(file), error)) << error;
  cv::Mat f;
  for (int i = 1; i <= 40; ++i) {
    ASSERT_EQ(video.read(f, error), VideoRead::Frame) << "frame " << i << ": " << error;
    EXPECT_EQ(video.packets(), i) << "frame " << i << " needed more packets than its own";
  }
  EXPECT_EQ(video.read(f, error), VideoRead::End);
}

TEST(FfmpegVideo, RefusesWhatIsNotAReadableVideoNamingIt) {
  const std::string garbage = test::scratch("not-a-video.mp4");
  {
    std::ofstream out(garbage, std::ios::binary);
    for (int i = 0; i < 4096; ++i)
      out.put(char((i * 7919) & 0xff));
  }
  FfmpegVideo video;
  std::string error;
  EXPECT_FALSE(video.open(file_options(garbage), error));
  EXPECT_NE(error.find(garbage), std::string::npos) << error;
  EXPECT_FALSE(video.is_open());

  const std::string empty = test::scratch("empty.mp4");
  std::ofstream(empty).close();
  EXPECT_FALSE(video.open(file_options(empty), error));
  EXPECT_NE(error.find(empty), std::string::npos) << error;

  cv::Mat f;
  EXPECT_EQ(video.read(f, error), VideoRead::Error); // nothing open
}

// A FIFO nobody writes would block open() in the kernel
// for ever, past every deadline; it is refused at once, named.
TEST(FfmpegVideo, AFifoIsRefusedAtOnceNotWaitedOn) {
  const std::string fifo = test::scratch("camera.fifo");
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  FfmpegVideo video;
  std::string error;
  EXPECT_FALSE(video.open(file_options(fifo), error)); // returns: a hang would never get here
  EXPECT_NE(error.find(fifo), std::string::npos) << error;
  EXPECT_NE(error.find("not a regular file"), std::string::npos) << error;
  std::filesystem::remove(fifo);
}

TEST(FfmpegVideo, RefusesFramesLargerThanItsBoundAtOpen) {
  const std::string file =
      write_clip("bound.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), {320, 240}, 3);
  ASSERT_FALSE(file.empty());
  FfmpegVideoOptions o = file_options(file);
  o.max_side = 256;
  FfmpegVideo video;
  std::string error;
  EXPECT_FALSE(video.open(o, error));
  EXPECT_NE(error.find("320x240, more than 256"), std::string::npos) << error;
  o.max_side = 320;
  EXPECT_TRUE(video.open(o, error)) << error;
}

// A network source whose server never answers gives up at its open
// timeout, with the reason.
TEST(FfmpegVideo, ANetworkOpenThatGetsNoAnswerTimesOut) {
  const SilentListener listener;
  ASSERT_GT(listener.port, 0) << "cannot listen on 127.0.0.1";
  FfmpegVideoOptions o;
  o.uri = "rtsp://127.0.0.1:" + std::to_string(listener.port) + "/stream";
  o.network = true;
  o.rtsp_transport = "tcp";
  o.open_timeout_s = 0.5;
  FfmpegVideo video;
  std::string error;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(video.open(o, error));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(s, 5.0) << "the open timeout was not kept";
  EXPECT_NE(error.find("timed out"), std::string::npos) << error;
  // How FFmpeg's wait was broken off is no reason of the camera's.
  EXPECT_EQ(error.find("Operation not permitted"), std::string::npos) << error;
  EXPECT_EQ(error.find("exit requested"), std::string::npos) << error;
}

// A file source reads files only: a playlist in a file that names a
// network address is refused, and nothing connects to it.
TEST(FfmpegVideo, AFileThatNamesTheNetworkOpensNoConnection) {
  const SilentListener listener;
  ASSERT_GT(listener.port, 0) << "cannot listen on 127.0.0.1";
  const std::string playlist = test::scratch("remote.m3u8");
  std::ofstream(playlist) << "#EXTM3U\n#EXT-X-TARGETDURATION:2\n#EXTINF:2.0,\nhttp://127.0.0.1:"
                          << listener.port << "/segment0.ts\n#EXT-X-ENDLIST\n";
  FfmpegVideo video;
  std::string error;
  EXPECT_FALSE(video.open(file_options(playlist), error));
  EXPECT_NE(error.find(playlist), std::string::npos) << error;
  ::fcntl(listener.fd, F_SETFL, O_NONBLOCK);
  const int peer = ::accept(listener.fd, nullptr, nullptr);
  EXPECT_LT(peer, 0) << "the file source connected to the address its playlist names";
  if (peer >= 0)
    ::close(peer);
}

// `in` copied to `out` (packets as they are) with a display matrix that
// rotates it counter-clockwise by `degrees`, as a phone writes one.
bool remux_rotated(const std::string& in, const std::string& out, double degrees) {
  AVFormatContext* src = nullptr;
  if (avformat_open_input(&src, in.c_str(), nullptr, nullptr) < 0)
    return false;
  bool ok = avformat_find_stream_info(src, nullptr) >= 0;
  AVFormatContext* dst = nullptr;
  ok = ok && avformat_alloc_output_context2(&dst, nullptr, "mp4", out.c_str()) >= 0;
  AVStream* st = ok ? avformat_new_stream(dst, nullptr) : nullptr;
  ok = st != nullptr && avcodec_parameters_copy(st->codecpar, src->streams[0]->codecpar) >= 0;
  if (ok) {
    st->codecpar->codec_tag = 0;
    st->time_base = src->streams[0]->time_base;
    auto* matrix = reinterpret_cast<int32_t*>(
        av_stream_new_side_data(st, AV_PKT_DATA_DISPLAYMATRIX, 9 * sizeof(int32_t)));
    ok = matrix != nullptr;
    if (ok)
      av_display_rotation_set(matrix, degrees);
  }
  ok = ok && avio_open(&dst->pb, out.c_str(), AVIO_FLAG_WRITE) >= 0 &&
       avformat_write_header(dst, nullptr) >= 0;
  AVPacket* pkt = av_packet_alloc();
  while (ok && av_read_frame(src, pkt) >= 0) {
    if (pkt->stream_index == 0) {
      av_packet_rescale_ts(pkt, src->streams[0]->time_base, st->time_base);
      pkt->stream_index = 0;
      ok = av_interleaved_write_frame(dst, pkt) >= 0;
    }
    av_packet_unref(pkt);
  }
  ok = ok && av_write_trailer(dst) >= 0;
  av_packet_free(&pkt);
  if (dst != nullptr && dst->pb != nullptr)
    avio_closep(&dst->pb);
  avformat_free_context(dst);
  avformat_close_input(&src);
  return ok;
}

// A clip with a display matrix comes out turned as OpenCV turns it (its
// default, CAP_PROP_ORIENTATION_AUTO), pixel for pixel, at the turned size.
TEST(FfmpegVideo, TurnsAFrameAsItsDisplayMatrixSaysAsOpenCvDoes) {
  const std::string plain =
      write_clip("upright.mp4", cv::VideoWriter::fourcc('a', 'v', 'c', '1'), {320, 240}, 5);
  if (plain.empty())
    GTEST_SKIP() << "OpenCV cannot write H.264 here";
  for (const double degrees : {-90.0, 90.0, 180.0}) {
    const std::string turned = test::scratch("turned" + std::to_string(int(degrees)) + ".mp4");
    ASSERT_TRUE(remux_rotated(plain, turned, degrees)) << degrees;
    const std::vector<cv::Mat> expected = frames_by_opencv(turned);
    ASSERT_EQ(expected.size(), 5u);
    FfmpegVideo video;
    std::string error;
    ASSERT_TRUE(video.open(file_options(turned), error)) << error;
    EXPECT_EQ(video.size(), expected[0].size()) << degrees;
    EXPECT_EQ(video.size(), degrees == 180.0 ? cv::Size(320, 240) : cv::Size(240, 320));
    cv::Mat f;
    for (size_t i = 0; i < expected.size(); ++i) {
      ASSERT_EQ(video.read(f, error), VideoRead::Frame) << error;
      ASSERT_EQ(f.size(), expected[i].size()) << degrees;
      EXPECT_EQ(cv::norm(f, expected[i], cv::NORM_INF), 0.0) << degrees << " frame " << i;
    }
  }
}

} // namespace

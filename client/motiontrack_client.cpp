// motiontrack-client: the command-line DDS client.
//   motiontrack-client streams                       one line per stream, its id first
//   motiontrack-client watch STREAM [--format text|json|mot] [--out FILE] [-n N]
//                                    every frame's tracks: a line, a JSON line, or MOT
//                                    lines; --out records to a file (JSON lines)
//   motiontrack-client add STREAM x,y,w,h [--label L]
//   motiontrack-client remove STREAM ID
//   motiontrack-client list STREAM
//   motiontrack-client add-stream SERVER ID URI      a camera added at runtime to the server
//   motiontrack-client add-stream SERVER --entry F   named SERVER (its server.name): the entry
//                                    `id: ID, uri: URI`, or a config stream entry in YAML
//   motiontrack-client remove-stream STREAM          the camera stopped and forgotten
//   motiontrack-client overlay STREAM --source URI --out FILE.mp4 [--tracks FILE] [-n N]
//                                    draws each frame's tracks on the same video, live
//                                    from DDS or replayed from a `watch --out` recording
// Exit status: 0 on success, 1 when the server refused (its reason on
// stderr), 2 on a usage error, 3 when no server answered in time. watch and
// overlay run until told to stop: SIGINT or SIGTERM ends them with 0 (an
// overlay's video finished) within half a second.
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "client/track_formats.h"
#include "net/client.h"
#include "net/limits.h"
#include "net/participant.h"
#include "net/track_json.h"

namespace net = motiontrack::net;
namespace mt = motiontrack;

namespace {

// Set by SIGINT and SIGTERM while watch or overlay runs. They stop by leaving
// their loop, so that the participant is deleted: servers and the other
// clients drop it at once instead of sending to it until its lease runs out
// (with many clients coming and going, that traffic was most of a watcher's
// CPU).
volatile std::sig_atomic_t stop_requested = 0;

void request_stop(int) {
  stop_requested = 1;
}

void stop_on_signals() {
  struct sigaction sa {};
  sa.sa_handler = request_stop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

cv::Scalar colour_of(int id) {
  static const cv::Scalar palette[] = {{255, 80, 80}, {80, 200, 80}, {80, 80, 255}, {0, 200, 255},
                                       {255, 0, 200}, {200, 200, 0}, {0, 128, 255}, {128, 0, 255}};
  return palette[size_t(id) % 8];
}

cv::Rect rect_of(const net::BoxF& b) {
  return {int(std::lround(b.x)), int(std::lround(b.y)), int(std::lround(b.w)),
          int(std::lround(b.h))};
}

// The mask of a track (COCO RLE, column-major, within its box), blended in.
void draw_mask(cv::Mat& img, const net::TrackData& t) {
  if (t.mask_counts.empty() || t.mask_width == 0 || t.mask_height == 0)
    return;
  cv::Mat m(int(t.mask_width), int(t.mask_height), CV_8U,
            cv::Scalar(0)); // transposed: column-major
  size_t pos = 0;
  bool on = false;
  for (const uint32_t run : t.mask_counts) {
    if (on)
      for (uint32_t k = 0; k < run && pos + k < m.total(); ++k)
        m.data[pos + k] = 255;
    pos += run;
    on = !on;
  }
  cv::Mat mask = m.t();
  cv::resize(mask, mask, rect_of(t.box).size(), 0, 0, cv::INTER_NEAREST);
  const cv::Rect r = rect_of(t.box) & cv::Rect({}, img.size());
  if (r.empty())
    return;
  cv::Mat roi = img(r), tint(r.size(), img.type(), colour_of(t.track_id));
  cv::Mat blended;
  cv::addWeighted(roi, 0.55, tint, 0.45, 0, blended);
  blended.copyTo(roi, mask(r - rect_of(t.box).tl()));
}

// Boxes, ids, labels, confidence, masks, the predicted box (thin) and the
// search region (dotted corners) of one frame.
void draw_frame(cv::Mat& img, const net::FrameData& f) {
  for (const auto& t : f.tracks) {
    const cv::Scalar c = colour_of(t.track_id);
    draw_mask(img, t);
    cv::rectangle(img, rect_of(t.search_region), c * 0.5, 1, cv::LINE_4);
    cv::rectangle(img, rect_of(t.predicted), c, 1, cv::LINE_AA);
    cv::rectangle(img, rect_of(t.box), c, t.state == net::TrackState::Tracking ? 2 : 1, cv::LINE_8);
    char text[128];
    std::snprintf(text, sizeof text, "%d %s %.2f%s", t.track_id, t.label.c_str(), t.confidence,
                  t.state == net::TrackState::Tracking ? "" : " (coasting)");
    cv::putText(img, text, {int(t.box.x), std::max(12, int(t.box.y) - 4)}, cv::FONT_HERSHEY_SIMPLEX,
                0.45, c, 1, cv::LINE_AA);
    const cv::Point centre(int(t.box.x + t.box.w / 2), int(t.box.y + t.box.h / 2));
    cv::arrowedLine(img, centre, centre + cv::Point(int(t.vx * 5), int(t.vy * 5)), c, 1);
  }
}

// Frames for the overlay: a batch, or nullopt once there are no more (the
// recording ended, or the server went quiet for the timeout).
using FrameFeed = std::function<std::optional<std::vector<net::FrameData>>()>;

// Draws each frame's tracks onto the source frame with the same number.
int run_overlay(const std::string& stream, const std::string& source, const std::string& out_file,
                int count, const FrameFeed& next) {
  cv::VideoCapture cap(source);
  if (!cap.isOpened()) {
    std::cerr << "cannot open the source " << source << "\n";
    return 2;
  }
  const double fps = cap.get(cv::CAP_PROP_FPS) > 0 ? cap.get(cv::CAP_PROP_FPS) : 25;
  cv::VideoWriter writer;
  cv::Mat img;
  int64_t next_index = 0; // index of the next source frame to read
  int written = 0;
  while (const auto frames = next()) {
    for (const auto& f : *frames) {
      // The source frame with the same number as the tracks' frame.
      while (next_index <= f.frame_seq && cap.read(img))
        ++next_index;
      if (next_index != f.frame_seq + 1 || img.empty())
        continue; // the source has no such frame (it ended, or the numbering differs)
      if (!writer.isOpened()) {
        writer.open(out_file, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, img.size());
        if (!writer.isOpened()) {
          std::cerr << "cannot write " << out_file << "\n";
          return 2;
        }
      }
      cv::Mat drawn = img.clone();
      draw_frame(drawn, f);
      writer.write(drawn);
      if (++written == count)
        break;
    }
    if (count > 0 && written >= count)
      break;
  }
  if (written == 0) {
    std::cerr << "no frames of stream '" << stream << "' to draw\n";
    return 3;
  }
  std::printf("wrote %d frames to %s\n", written, out_file.c_str());
  return 0;
}

bool parse_box(const std::string& s, net::BoxF& b) {
  std::stringstream ss(s);
  char c1, c2, c3;
  return bool(ss >> b.x >> c1 >> b.y >> c2 >> b.w >> c3 >> b.h) && c1 == ',' && c2 == ',' &&
         c3 == ',' && ss.peek() == EOF;
}

// Everything the command line says.
struct Args {
  std::string dds_config;
  double timeout = 5;
  net::DdsSecurity security;
  int domain = 0;
  std::string stream, box, label, server, uri, entry_file, source, out_file;
  bool as_json = false, reliable = false;
  std::string format = "text", record_file, tracks_file;
  int count = 0, id = 0;
};

struct Subcommands {
  CLI::App *streams, *watch, *add, *remove, *list, *add_stream, *remove_stream, *overlay;
  CLI::Option* format;
};

Subcommands define_command_line(CLI::App& app, Args& a) {
  app.add_option("--dds-config", a.dds_config,
                 "Cyclone DDS XML (default: CYCLONEDDS_URI, else the loopback-only config)");
  app.add_option("--timeout", a.timeout, "seconds to wait for a server");
  app.add_option("--security", a.security.dir,
                 "DDS Security: the folder scripts/make-dds-security.sh made (off when not given)");
  app.add_option("--identity", a.security.identity,
                 "DDS Security: this client's identity in that folder (operator, viewer, ...)");
  app.add_option("--domain", a.domain, "DDS domain id (the server's dds.domain)")
      ->check(CLI::Range(0, 232));
  app.require_subcommand(1);
  Subcommands c{};
  c.streams = app.add_subcommand("streams", "list the streams, one line each");
  c.streams->add_flag(
      "--json", a.as_json,
      "one JSON object per stream (the gateway's status encoding, net/track_json.h)");
  c.watch = app.add_subcommand("watch", "print every frame's tracks");
  c.watch->add_option("stream", a.stream)->required();
  c.format = c.watch->add_option("--format", a.format,
                                 "text | json (one object per frame, masks included) | "
                                 "mot (MOTChallenge lines frame,id,x,y,w,h,conf,-1,-1,-1)");
  c.format->check(CLI::IsMember({"text", "json", "mot"}));
  c.watch->add_flag("--json", a.as_json, "the same as --format json");
  c.watch->add_option("--out", a.record_file,
                      "write the lines to this file instead of stdout (JSON lines unless "
                      "--format says otherwise: a recording that overlay --tracks replays)");
  c.watch->add_option("-n,--count", a.count, "stop after this many frames (0: never)");
  c.watch->add_flag("--reliable", a.reliable,
                    "reliable reader (needs a server with dds.reliable_tracks)");
  c.add = app.add_subcommand("add", "add a target");
  c.add->add_option("stream", a.stream)->required();
  c.add->add_option("box", a.box, "x,y,w,h in frame pixels")->required();
  c.add->add_option("--label", a.label);
  c.remove = app.add_subcommand("remove", "remove a target");
  c.remove->add_option("stream", a.stream)->required();
  c.remove->add_option("id", a.id)->required();
  c.list = app.add_subcommand("list", "list a stream's targets");
  c.list->add_option("stream", a.stream)->required();
  c.add_stream = app.add_subcommand("add-stream", "add a camera to a running server");
  c.add_stream
      ->add_option("server", a.server, "the server's name (server.name; every reply says it)")
      ->required();
  c.add_stream->add_option("id", a.stream, "the new stream's id");
  c.add_stream->add_option("uri", a.uri, "its source (rtsp://..., a file, a folder, /dev/video0)");
  c.add_stream->add_option("--entry", a.entry_file,
                           "a stream entry in YAML, with the keys of a config's streams list");
  c.remove_stream = app.add_subcommand("remove-stream", "stop a camera and forget it");
  c.remove_stream->add_option("stream", a.stream)->required();
  c.overlay = app.add_subcommand("overlay", "draw the tracks onto the same video");
  c.overlay->add_option("stream", a.stream)->required();
  c.overlay
      ->add_option("--source", a.source, "the video the server reads (file, folder pattern, rtsp)")
      ->required();
  c.overlay->add_option("--out", a.out_file, "the video to write (.mp4)")->required();
  c.overlay->add_option("--tracks", a.tracks_file,
                        "replay a recording (watch --out) instead of listening on DDS");
  c.overlay->add_option("-n,--count", a.count,
                        "stop after this many frames (0: when the stream stops)");
  c.overlay->add_flag("--reliable", a.reliable,
                      "reliable reader (needs a server with dds.reliable_tracks)");
  return c;
}

// overlay --tracks: a recording needs no server; frames in batches of one,
// to the end.
int overlay_recording(const Args& a) {
  mt::RecordingReader recording(a.tracks_file);
  return run_overlay(a.stream, a.source, a.out_file, a.count,
                     [&]() -> std::optional<std::vector<net::FrameData>> {
                       net::FrameData f;
                       if (!recording.next(f, a.stream))
                         return std::nullopt;
                       return std::vector<net::FrameData>{std::move(f)};
                     });
}

// overlay: the stream's frames as DDS brings them, until a signal or the
// server has been quiet for the timeout.
int overlay_live(net::Client& client, const Args& a) {
  auto last = std::chrono::steady_clock::now();
  return run_overlay(
      a.stream, a.source, a.out_file, a.count, [&]() -> std::optional<std::vector<net::FrameData>> {
        for (;;) {
          if (stop_requested)
            return std::nullopt;
          auto frames = client.frames(0.5);
          if (!frames.empty()) {
            last = std::chrono::steady_clock::now();
            return frames;
          }
          if (std::chrono::steady_clock::now() - last > std::chrono::duration<double>(a.timeout))
            return std::nullopt;
        }
      });
}

int list_streams(net::Client& client, const Args& a) {
  const auto all = client.streams(a.timeout);
  if (all.empty()) {
    std::cerr << "no server answered within " << a.timeout << " s\n";
    return 3;
  }
  for (const auto& s : all) {
    if (a.as_json) {
      std::printf("%s\n", net::status_to_json(s)
                              .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)
                              .c_str());
      continue;
    }
    std::printf("%s %s %s %ux%u %.1f fps (%.1f measured) %u targets %llu processed %llu dropped "
                "%llu reconnects%s%s\n",
                s.stream_id.c_str(), s.state.c_str(), s.uri.c_str(), s.width, s.height, s.fps,
                s.measured_fps, s.targets, (unsigned long long)s.processed,
                (unsigned long long)s.dropped, (unsigned long long)s.reconnects,
                s.last_error.empty() ? "" : " last error: ", s.last_error.c_str());
  }
  return 0;
}

void print_frame(std::FILE* out, const std::string& format, const net::FrameData& f) {
  if (format == "json") {
    std::fprintf(out, "%s\n", mt::frame_to_json(f).dump().c_str());
  } else if (format == "mot") {
    std::fputs(mt::frame_to_mot(f).c_str(), out);
  } else {
    std::fprintf(out, "%s frame %lld:", f.stream_id.c_str(), (long long)f.frame_seq);
    for (const auto& t : f.tracks)
      std::fprintf(out, " [%d %s %.0f,%.0f,%.0fx%.0f %.2f]", t.track_id, net::to_string(t.state),
                   t.box.x, t.box.y, t.box.w, t.box.h, t.confidence);
    std::fprintf(out, "\n");
  }
}

int watch_stream(net::Client& client, const Args& a) {
  std::FILE* out = stdout;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> record(nullptr, std::fclose);
  if (!a.record_file.empty()) {
    record.reset(std::fopen(a.record_file.c_str(), "w"));
    if (!record) {
      std::cerr << "cannot write " << a.record_file << "\n";
      return 2;
    }
    out = record.get();
  }
  // A write that fails (a full disk, /dev/full) ends the watch with the
  // file named, rather than a recording that stops short behind exit 0.
  const std::string out_name = a.record_file.empty() ? "standard output" : a.record_file;
  const auto write_failed = [&] {
    if (std::fflush(out) == 0 && !std::ferror(out))
      return false;
    std::cerr << "cannot write " << out_name << ": " << std::strerror(errno) << "\n";
    return true;
  };
  const auto finish = [&] {
    if (write_failed())
      return 4;
    if (record && std::fclose(record.release()) != 0) {
      std::cerr << "cannot write " << out_name << ": " << std::strerror(errno) << "\n";
      return 4;
    }
    return 0;
  };
  int seen = 0;
  auto last = std::chrono::steady_clock::now();
  for (;;) {
    if (stop_requested)
      return finish();
    const auto frames = client.frames(0.5);
    if (frames.empty()) {
      if (std::chrono::steady_clock::now() - last > std::chrono::duration<double>(a.timeout)) {
        std::cerr << "no frames of stream '" << a.stream << "' for " << a.timeout << " s\n";
        return 3;
      }
      continue;
    }
    last = std::chrono::steady_clock::now();
    for (const auto& f : frames) {
      print_frame(out, a.format, f);
      if (write_failed())
        return 4;
      if (a.count > 0 && ++seen >= a.count)
        return finish();
    }
  }
}

// add-stream's spec: the --entry file's YAML, or "id: ...\nuri: ...";
// nullopt, with the reason on stderr, when the command line is not usable.
std::optional<std::string> stream_spec(const Args& a) {
  if (!a.entry_file.empty() == !a.stream.empty()) {
    std::cerr << "add-stream: give ID and URI, or --entry FILE\n";
    return std::nullopt;
  }
  if (!a.entry_file.empty()) {
    std::ifstream in(a.entry_file);
    std::stringstream text;
    text << in.rdbuf();
    if (!in) {
      std::cerr << "cannot read " << a.entry_file << "\n";
      return std::nullopt;
    }
    return text.str();
  }
  if (a.uri.empty()) {
    std::cerr << "add-stream: URI missing\n";
    return std::nullopt;
  }
  // JSON strings are YAML's double-quoted scalars: any id and uri kept exactly.
  return "id: " + nlohmann::json(a.stream).dump() + "\nuri: " + nlohmann::json(a.uri).dump() + "\n";
}

// The command the subcommand asks for; nullopt (the reason on stderr) when
// its arguments are not usable.
std::optional<net::CommandData> command_of(const Subcommands& sub, const Args& a) {
  net::CommandData c;
  c.stream_id = a.stream;
  if (*sub.add) {
    c.kind = net::CommandKind::AddTarget;
    if (!parse_box(a.box, c.box)) {
      std::cerr << "box '" << a.box << "': expected x,y,w,h (four numbers)\n";
      return std::nullopt;
    }
    c.label = a.label;
  } else if (*sub.remove) {
    c.kind = net::CommandKind::RemoveTarget;
    c.track_id = a.id;
  } else if (*sub.add_stream) {
    c.kind = net::CommandKind::AddStream;
    c.server = a.server;
    const std::optional<std::string> spec = stream_spec(a);
    if (!spec)
      return std::nullopt;
    c.spec = *spec;
    c.stream_id.clear();
  } else if (*sub.remove_stream) {
    c.kind = net::CommandKind::RemoveStream;
  } else {
    c.kind = net::CommandKind::ListTargets;
  }
  return c;
}

void print_reply(const Subcommands& sub, const Args& a, const net::ReplyData& reply) {
  if (*sub.add)
    std::printf("%d\n", reply.track_id);
  else if (*sub.remove)
    std::printf("removed %d\n", reply.track_id);
  else if (*sub.add_stream)
    std::printf("added on server %s\n", net::printable(reply.server).c_str());
  else if (*sub.remove_stream)
    std::printf("removed stream %s%s%s\n", a.stream.c_str(), reply.note.empty() ? "" : ": ",
                net::printable(reply.note).c_str());
  else
    for (const auto& t : reply.targets)
      std::printf("%d %s %s %.0f,%.0f,%.0f,%.0f\n", t.track_id,
                  t.label.empty() ? "-" : t.label.c_str(), net::to_string(t.state), t.box.x,
                  t.box.y, t.box.w, t.box.h);
}

// add, remove, list, add-stream, remove-stream: one command and its reply.
int command_round_trip(net::Client& client, const Subcommands& sub, const Args& a) {
  const std::optional<net::CommandData> c = command_of(sub, a);
  if (!c)
    return 2;
  const auto reply = client.call(*c, a.timeout);
  if (!reply) {
    std::cerr << "no reply within " << a.timeout << " s (is motiontrack-server running?)\n";
    return 3;
  }
  if (!reply->ok) {
    std::cerr << "refused: " << reply->error << "\n";
    return 1;
  }
  print_reply(sub, a, *reply);
  return 0;
}

} // namespace

// Every subcommand; main() adds the check of standard output.
int run_client(int argc, char** argv) {
  CLI::App app{"MotionTrack DDS client"};
  Args a;
  const Subcommands sub = define_command_line(app, a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is 0; every usage error is 2, as docs/clients.md says (CLI11's own
    // codes are 100 and up).
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (a.as_json)
    a.format = "json";
  else if (!a.record_file.empty() && sub.format->count() == 0)
    a.format = "json"; // a recording, unless asked otherwise

  try {
    if (*sub.overlay && !a.tracks_file.empty())
      return overlay_recording(a);
    if (a.security.enabled() && a.security.identity.empty()) {
      std::fprintf(stderr, "--security needs --identity\n");
      return 2;
    }
    net::Participant participant(a.dds_config, uint32_t(a.domain), a.security);
    net::QosParams qos;
    qos.reliable_tracks = a.reliable;
    const bool follows_a_stream = *sub.watch || *sub.overlay;
    net::Client client(participant, qos, follows_a_stream ? a.stream : std::string());
    if (follows_a_stream)
      stop_on_signals();
    if (*sub.overlay)
      return overlay_live(client, a);
    if (*sub.streams)
      return list_streams(client, a);
    if (*sub.watch)
      return watch_stream(client, a);
    return command_round_trip(client, sub, a);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
}

int main(int argc, char** argv) {
  const int rc = run_client(argc, argv);
  // Whatever the subcommand printed must have reached its destination.
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
    std::fprintf(stderr, "cannot write standard output: %s\n", std::strerror(errno));
    return rc == 0 ? 4 : rc;
  }
  return rc;
}

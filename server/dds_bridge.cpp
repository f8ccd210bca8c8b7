#include "server/dds_bridge.h"

#include <algorithm>
#include <chrono>
#include <optional>

#include "net/limits.h"

namespace motiontrack {

std::vector<uint32_t> rle_encode(const cv::Mat& mask) {
  std::vector<uint32_t> counts;
  if (mask.empty())
    return counts;
  const cv::Mat cols = mask.t(); // rows of the transpose are the mask's columns
  bool on = false;
  uint32_t run = 0;
  for (int r = 0; r < cols.rows; ++r)
    for (int c = 0; c < cols.cols; ++c) {
      const bool v = cols.at<uchar>(r, c) != 0;
      if (v != on) {
        counts.push_back(run);
        run = 0;
        on = v;
      }
      ++run;
    }
  counts.push_back(run);
  return counts;
}

cv::Mat rle_decode(const std::vector<uint32_t>& counts, int width, int height) {
  cv::Mat cols(width, height, CV_8U, cv::Scalar(0));
  size_t pos = 0;
  bool on = false;
  for (const uint32_t run : counts) {
    for (uint32_t k = 0; k < run && pos < cols.total(); ++k, ++pos)
      if (on)
        cols.data[pos] = 255;
    on = !on;
  }
  return cols.t();
}

namespace {

net::BoxF box_f(const Box& b) {
  return {float(b.x), float(b.y), float(b.w), float(b.h)};
}

net::TrackData to_net(const std::string& stream, const FrameTracks& f, const TrackRecord& t) {
  net::TrackData d;
  d.stream_id = stream;
  d.track_id = t.id;
  d.frame_seq = f.sequence;
  d.capture_ns = f.capture_ns;
  d.publish_ns = f.publish_ns;
  const TargetResult& r = t.result;
  d.box = box_f(r.box);
  d.confidence = float(r.confidence);
  d.state = r.state == TrackState::Tracking   ? net::TrackState::Tracking
            : r.state == TrackState::Coasting ? net::TrackState::Coasting
                                              : net::TrackState::Lost;
  d.vx = float(r.velocity.x);
  d.vy = float(r.velocity.y);
  // For the next frame, as the topic says: the motion model's box one
  // interval ahead and the region that would be searched around it (for a
  // target just added: the box itself).
  if (r.next_predicted.valid()) {
    d.predicted = box_f(r.next_predicted);
    const double side = r.next_search_side;
    d.search_region =
        box_f(Box::from_centre(r.next_predicted.cx(), r.next_predicted.cy(), side, side));
  } else {
    d.predicted = d.search_region = box_f(r.box);
  }
  for (int i = 0; i < 6; ++i)
    d.covariance[size_t(i)] = float(r.covariance[size_t(i)]);
  d.label = t.label;
  d.object_class = t.object_class;
  d.class_score = t.class_score;
  if (!t.mask.empty()) {
    d.mask_width = uint32_t(t.mask.cols);
    d.mask_height = uint32_t(t.mask.rows);
    d.mask_counts = rle_encode(t.mask);
  }
  return d;
}

} // namespace

net::FrameData to_net(const FrameTracks& f) {
  net::FrameData d;
  d.stream_id = f.stream_id;
  d.frame_seq = f.sequence;
  d.capture_ns = f.capture_ns;
  d.publish_ns = f.publish_ns;
  d.width = uint32_t(f.frame_size.width);
  d.height = uint32_t(f.frame_size.height);
  for (const auto& t : f.tracks)
    d.tracks.push_back(to_net(f.stream_id, f, t));
  for (const EndedTrack& e : f.ended) {
    d.ended.push_back(e.id);
    d.ended_reasons.push_back(e.reason);
  }
  return d;
}

net::StatusData to_net(const StreamStatus& s) {
  net::StatusData d;
  d.stream_id = s.id;
  d.uri = s.uri;
  d.kind = to_string(s.kind);
  d.width = uint32_t(s.size.width);
  d.height = uint32_t(s.size.height);
  d.fps = s.fps;
  d.measured_fps = s.measured_fps;
  d.state = to_string(s.state);
  d.captured = s.captured;
  d.processed = s.processed;
  d.dropped = s.dropped;
  d.skipped = s.skipped;
  d.reconnects = s.reconnects;
  d.targets = uint32_t(std::max(0, s.targets));
  d.last_error = s.last_error;
  return d;
}

// A DDS error throws: the publish stage contains it (counted in /metrics as
// a fault of "sink dds", reported with a rate limit), and the next frame
// tries again.
void DdsTrackSink::on_frame(const FrameTracks& f) {
  if (!mine(f.stream_id))
    return;
  const net::FrameData d = to_net(f);
  pub_->publish_frame(d);
  std::vector<int32_t>& live = last_tracks_[f.stream_id];
  live.clear();
  for (const auto& t : d.tracks)
    live.push_back(t.track_id);
  net::MotionData m;
  m.stream_id = f.stream_id;
  m.frame_seq = f.sequence;
  for (int i = 0; i < 9; ++i)
    m.h[size_t(i)] = f.motion.H(i / 3, i % 3);
  m.applied = f.motion.applied;
  m.static_camera = f.motion.static_camera;
  pub_->publish_motion(m);
}

void DdsTrackSink::on_status(const StreamStatus& s) {
  if (!mine(s.id))
    return;
  pub_->publish_status(to_net(s));
}

void DdsTrackSink::on_stream_removed(const std::string& stream_id) {
  if (!mine(stream_id))
    return;
  const auto it = last_tracks_.find(stream_id);
  std::vector<int32_t> tracks;
  if (it != last_tracks_.end()) {
    tracks = std::move(it->second);
    last_tracks_.erase(it);
  }
  pub_->dispose_stream(stream_id, tracks);
}

namespace {

// add-stream: addressed by server name, the entry read by the config's
// rules, added to the pipeline, then kept in the state file (or taken out
// again when the file cannot be written, so that what runs is what a
// restart brings back).
void add_stream(CommandTarget& t, const net::CommandData& c, net::ReplyData& r) {
  r.has_stream = c.server == t.server_name;
  r.ok = false;
  if (!r.has_stream) {
    r.error = "this is server '" + t.server_name + "', not '" + net::printable(c.server) + "'";
    return;
  }
  if (!t.streams) {
    r.error = "this server does not add streams at runtime";
    return;
  }
  if (const std::string why = net::spec_problem(c.spec); !why.empty()) {
    r.error = "spec " + why;
    return;
  }
  StreamParams sp;
  try {
    sp = parse_stream_entry(c.spec, "add-stream", t.base_dir);
  } catch (const ConfigError& e) {
    r.error = e.what();
    return;
  }
  if (sp.standby) {
    r.error = "add-stream: stream.standby: a standby is configured, not added at runtime";
    return;
  }
  if (std::string why = t.pipeline.add_stream(sp); !why.empty()) {
    r.error = why;
    return;
  }
  try {
    t.streams->added(sp.id, c.spec);
  } catch (const std::exception& e) {
    t.pipeline.remove_stream(sp.id).wait_for(std::chrono::seconds(30));
    r.error = std::string(e.what()) + " (the stream was not added)";
    return;
  }
  r.ok = true;
}

// How long a remove-stream reply waits for the stream to have gone.
constexpr std::chrono::milliseconds kRemovalReplyWait{1000};
// How long a target command waits for its stream's next frame.
constexpr std::chrono::seconds kTargetReplyWait{5};

std::optional<AddTargetResult> ready(std::future<AddTargetResult>& f) {
  if (f.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
    return std::nullopt;
  return f.get();
}

net::Answer remove_stream(CommandTarget& t, const net::CommandData& c, net::ReplyData r) {
  r.ok = false;
  if (!t.streams) {
    r.error = "this server does not remove streams at runtime";
    return r;
  }
  auto f = std::make_shared<std::future<AddTargetResult>>(t.pipeline.remove_stream(c.stream_id));
  std::optional<AddTargetResult> answered = ready(*f);
  if (answered && !answered->ok) { // unknown, already going: nothing changed
    r.error = answered->error;
    return r;
  }
  // The stream is going, which cannot be undone: kept out of the next start
  // now, then its last frames are waited for.
  try {
    t.streams->removed(c.stream_id);
  } catch (const std::exception& e) {
    r.error = std::string(e.what()) + " (the stream is removed, but a restart brings it back)";
    return r;
  }
  r.ok = true;
  if (answered) // already drained
    return r;
  // Usually drained in tens of milliseconds. The wait is bounded well under
  // a caller's command timeout (3 s by default): a stream slow to drain (a
  // busy detector, a source stuck in a read) is reported as going, and its
  // status says "removed" when it has gone.
  const auto until = std::chrono::steady_clock::now() + kRemovalReplyWait;
  return net::Answer([f, r, until]() mutable -> std::optional<net::ReplyData> {
    if (ready(*f))
      return r;
    if (std::chrono::steady_clock::now() < until)
      return std::nullopt;
    r.note = "removal under way: its last frames have not drained yet; its status says "
             "\"removed\" when it has gone";
    return r;
  });
}

// A target command is carried out by its stream's next frame: answered then,
// or with a time-out when the stream processes none.
net::Answer when_applied(std::future<AddTargetResult> result, net::ReplyData r, bool report_id) {
  auto f = std::make_shared<std::future<AddTargetResult>>(std::move(result));
  const auto until = std::chrono::steady_clock::now() + kTargetReplyWait;
  const auto reply = [r, report_id](const AddTargetResult& a) {
    net::ReplyData out = r;
    out.ok = a.ok;
    out.error = a.error;
    if (report_id)
      out.track_id = a.id;
    return out;
  };
  if (std::optional<AddTargetResult> a = ready(*f))
    return reply(*a);
  return net::Answer([f, until, reply]() -> std::optional<net::ReplyData> {
    if (std::optional<AddTargetResult> a = ready(*f))
      return reply(*a);
    if (std::chrono::steady_clock::now() < until)
      return std::nullopt;
    return reply(AddTargetResult{false, 0, "timed out: the stream processed no frame for 5 s"});
  });
}

} // namespace

net::Answer handle_command(LivePipeline& pipeline, const net::CommandData& c) {
  CommandTarget t{pipeline, {}, nullptr, {}};
  return handle_command(t, c);
}

net::Answer handle_command(CommandTarget& target, const net::CommandData& c) {
  LivePipeline& pipeline = target.pipeline;
  net::ReplyData r;
  r.server = target.server_name;
  // Checked where commands enter: from any DDS participant on the domain.
  if (std::string why = net::text_problem(c.stream_id, net::kMaxStreamIdLength); !why.empty()) {
    r.ok = false;
    r.error = "stream_id " + why;
    return r;
  }
  if (std::string why = net::text_problem(c.label, net::kMaxLabelLength); !why.empty()) {
    r.ok = false;
    r.error = "label " + why;
    return r;
  }
  if (std::string why = net::text_problem(c.server, net::kMaxServerNameLength); !why.empty()) {
    r.ok = false;
    r.error = "server " + why;
    return r;
  }
  const auto& ids = pipeline.stream_ids();
  r.has_stream = std::find(ids.begin(), ids.end(), c.stream_id) != ids.end();
  switch (c.kind) {
  case net::CommandKind::AddTarget:
    return when_applied(
        pipeline.add_target(c.stream_id, {c.box.x, c.box.y, c.box.w, c.box.h}, c.label), r, true);
  case net::CommandKind::RemoveTarget:
    r.track_id = c.track_id;
    return when_applied(pipeline.remove_target(c.stream_id, c.track_id), r, false);
  case net::CommandKind::ListTargets: {
    std::vector<TrackRecord> tracks;
    if (!pipeline.list_targets(c.stream_id, tracks)) {
      r.ok = false;
      r.error = "unknown stream '" + c.stream_id + "'";
      break;
    }
    FrameTracks f;
    f.stream_id = c.stream_id;
    for (const auto& t : tracks)
      r.targets.push_back(to_net(c.stream_id, f, t));
    r.ok = true;
    break;
  }
  case net::CommandKind::AddStream:
    add_stream(target, c, r);
    break;
  case net::CommandKind::RemoveStream:
    return remove_stream(target, c, r);
  default:
    r.ok = false;
    r.error = "unknown command kind " + std::to_string(int(c.kind));
  }
  return r;
}

} // namespace motiontrack

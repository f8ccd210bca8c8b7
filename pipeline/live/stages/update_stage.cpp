#include "pipeline/live/stages/update_stage.h"

#include "pipeline/live/target_places.h"

#include <algorithm>
#include <chrono>
#include <thread>

namespace motiontrack::live {

void UpdateStage::apply_commands(LiveStream& s, FramePacket& p, std::vector<EndedTrack>& ended,
                                 std::vector<TrackRecord>& added, std::vector<Answer>& answers) {
  StreamTracker& tr = *s.tracker;
  // A target that cannot start (its box, or a template the detector could
  // not make) gives its place back and says why; 0 means it did not start.
  const auto refuse = [&](const std::string& why) {
    give_back_places(s.target_count, ctx_.total_targets);
    std::lock_guard lock(s.status_mu);
    s.last_error = why;
  };
  std::string template_error;
  const auto add = [&](const Box& box, const std::string& label, int given_id = 0) {
    int id = 0;
    try {
      id = tr.add_target(p.frame.bgr, box, p.time, given_id);
    } catch (const std::exception& e) {
      ctx_.faults.record("detector template", e.what());
      template_error = std::string("the detector could not start the target: ") + e.what();
      refuse(template_error);
      return 0;
    }
    s.tags[id] = {label, {}, 0};
    TrackRecord rec;
    rec.id = id;
    rec.label = label;
    rec.result.id = id;
    rec.result.box = rec.result.predicted = box;
    rec.result.confidence = 1;
    added.push_back(rec);
    return id;
  };
  if (p.index == 0) {
    // The config cannot know a file's or camera's frame size: an initial
    // box is checked here, against the first frame, by the runtime API's
    // rule (clipped to the frame; refused only when wholly outside), and one
    // that fails is refused alone. Every refusal is logged and kept.
    const cv::Size size = p.frame.bgr.size();
    std::string refusals;
    for (size_t i = 0; i < s.params.targets.size(); ++i) {
      const auto& t = s.params.targets[i];
      if (const auto clipped = clipped_to_frame(t.box, size.width, size.height)) {
        add(*clipped, t.label, t.id);
        continue;
      }
      const std::string why = "initial target " + std::to_string(i + 1) +
                              (t.label.empty() ? "" : " ('" + t.label + "')") +
                              " refused: " + frame_refusal(t.box, size.width, size.height);
      refusals += (refusals.empty() ? "" : "; ") + why;
      refuse(refusals);
    }
    if (!refusals.empty()) // one report naming every refused target of the stream
      ctx_.faults.record("initial targets of " + s.params.id, refusals);
  }
  Command c;
  while (s.commands.try_dequeue(c)) {
    if (c.kind == Command::Kind::Add) {
      const int id = add(c.box, c.label);
      answers.push_back({std::move(c), id != 0, id, id != 0 ? std::string() : template_error});
    } else if (tr.remove_target(c.id)) {
      s.tags.erase(c.id);
      ended.push_back({c.id, "removed"});
      give_back_places(s.target_count, ctx_.total_targets);
      const int id = c.id;
      answers.push_back({std::move(c), true, id, {}});
    } else {
      const int id = c.id;
      answers.push_back({std::move(c), false, id,
                         "stream '" + s.params.id + "' has no target " + std::to_string(id)});
    }
  }
}

void UpdateStage::update(LiveStream& s) {
  PacketPtr p = std::move(s.in_flight);
  s.stage_time[int(Stage::Detection)].record_ns(elapsed_since(p->detect_start_ns));
  const int64_t t0 = steady_now_ns();
  StreamTracker& tr = *s.tracker;
  auto out = std::make_unique<FrameTracks>();
  out->stream_id = s.params.id;
  out->sequence = p->frame.number;
  out->index = p->index;
  out->capture_ns = p->frame.capture_ns;
  out->media_s = p->frame.media_s;
  out->frame_size = p->frame.bgr.size();
  out->motion = p->motion;
  for (size_t i = 0; i < p->ids.size(); ++i) {
    TrackRecord rec;
    rec.id = p->ids[i];
    const LiveStream::Tag& tag = s.tags[rec.id];
    rec.label = tag.label;
    rec.object_class = tag.object_class;
    rec.class_score = tag.class_score;
    rec.result = tr.finish(rec.id, p->detections[i]);
    // The mask belongs to the detection: published when the output is it.
    if (rec.result.updated && !ctx_.tracker_params.output_posterior)
      rec.mask = p->detections[i].mask;
    out->tracks.push_back(std::move(rec));
  }
  count_faulty_frame(s, *p);
  // The tracker's lifecycle: tracks lost on this frame are gone now.
  for (const int id : tr.end_frame()) {
    s.tags.erase(id);
    out->ended.push_back({id, "lost"});
    give_back_places(s.target_count, ctx_.total_targets);
    s.find_objects_next = true; // automatic targets: look again at once
  }
  std::vector<TrackRecord> added;
  std::vector<Answer> answers;
  apply_commands(s, *p, out->ended, added, answers);
  if (s.auto_targets)
    run_auto_targets(s, *p, *out, added);
  // What flow(k+2) keeps out of its background: every target as it now stands.
  s.motion.record(p->index, tr.target_boxes());
  for (auto& rec : added)
    out->tracks.push_back(std::move(rec));
  {
    // list_targets' answer, set before the commands are answered: a client
    // whose add or remove has been answered lists what it did (read your
    // writes), even while the frame is still on its way to the sinks.
    std::lock_guard lock(s.status_mu);
    s.last_tracks.clear();
    for (const auto& rec : out->tracks)
      if (std::none_of(out->ended.begin(), out->ended.end(),
                       [&](const EndedTrack& e) { return e.id == rec.id; }))
        s.last_tracks.push_back(rec);
  }
  for (Answer& a : answers)
    reply(a.command, a.ok, a.id, a.error);
  out->frame = std::move(p->frame.bgr);
  s.stage_time[int(Stage::Update)].record_ns(elapsed_since(t0));
  while (!ctx_.to_publish.try_push(out)) {
    // Full (256 frames): the publish stage is cheap and only ever briefly
    // behind, so a short sleep rather than a doorbell of its own.
    ctx_.publish_bell.ring();
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ctx_.publish_bell.ring();
  // release: the recorded boxes and the tracker's state are complete before
  // flow(k+2) and prediction(k+1) may start.
  s.updated_upto.store(p->index, std::memory_order_release);
  s.busy.store(false, std::memory_order_release);
  ctx_.flow_bell.ring();
  ctx_.predict_bell.ring();
}

namespace {

// The tracks as they stand after this frame's commands: not the ones that
// ended, and those added now.
std::vector<TargetResult> standing_tracks(const FrameTracks& out,
                                          const std::vector<TrackRecord>& added) {
  std::vector<TargetResult> results;
  for (const TrackRecord& rec : out.tracks)
    if (std::none_of(out.ended.begin(), out.ended.end(),
                     [&](const EndedTrack& e) { return e.id == rec.id; }))
      results.push_back(rec.result);
  for (const TrackRecord& rec : added)
    results.push_back(rec.result);
  return results;
}

// A confirmation's score is the track's from this frame on.
void take_confirmations(LiveStream& s, const AutoTargetRound& round, FrameTracks& out) {
  for (const auto& [id, score] : round.confirmed) {
    const auto tag = s.tags.find(id);
    if (tag == s.tags.end())
      continue;
    tag->second.class_score = score;
    for (TrackRecord& rec : out.tracks)
      if (rec.id == id)
        rec.class_score = score;
  }
}

// A started track's record on its first frame, labelled with its class.
TrackRecord started_record(LiveStream& s, const StartedTarget& t) {
  const auto& names = s.object_class_names;
  TrackRecord rec;
  rec.id = t.id;
  rec.label = rec.object_class = t.class_id >= 0 && size_t(t.class_id) < names.size()
                                     ? names[size_t(t.class_id)]
                                     : std::string();
  rec.class_score = t.score;
  s.tags[t.id] = {rec.label, rec.object_class, rec.class_score};
  rec.result.id = t.id;
  rec.result.box = rec.result.predicted = t.box;
  rec.result.confidence = 1;
  return rec;
}

} // namespace

void UpdateStage::run_auto_targets(LiveStream& s, const FramePacket& p, FrameTracks& out,
                                   std::vector<TrackRecord>& added) {
  StreamTracker& tr = *s.tracker;
  // Each start takes a place of the stream's and the server's budget.
  const auto may_start = [&](const ScoredBox&) {
    TargetPlaces::Full full{};
    auto places = TargetPlaces::claim(s.target_count, ctx_.params.max_targets_per_stream,
                                      ctx_.total_targets, ctx_.params.max_targets, 1, full);
    if (places)
      places->keep();
    return places.has_value();
  };
  const AutoTargetFrame frame{p.frame.bgr, p.time, p.frame.media_s};
  const std::vector<TargetResult> standing = standing_tracks(out, added);
  const AutoTargetRound round =
      p.find_objects ? s.auto_targets->apply(tr, frame, standing, p.objects, may_start)
                     : s.auto_targets->end_departed(tr, frame, standing);
  for (const std::string& why : round.failed) {
    give_back_places(s.target_count, ctx_.total_targets);
    ctx_.faults.record("detector template", why);
  }
  for (const auto& [id, reason] : round.ended) {
    s.tags.erase(id);
    out.ended.push_back({id, reason});
    give_back_places(s.target_count, ctx_.total_targets);
    // A track added on this frame that ends on it too is not listed.
    added.erase(std::remove_if(added.begin(), added.end(),
                               [id = id](const TrackRecord& r) { return r.id == id; }),
                added.end());
  }
  take_confirmations(s, round, out);
  for (const StartedTarget& t : round.started)
    added.push_back(started_record(s, t));
}

void UpdateStage::count_faulty_frame(LiveStream& s, const FramePacket& p) {
  if (p.ids.empty())
    return; // nothing was asked of the detector: no evidence either way
  if (p.faulted.load(std::memory_order_relaxed) < int(p.ids.size())) {
    s.faulty_frames = 0;
    return;
  }
  const int limit = ctx_.params.fail_after_faulty_frames;
  if (++s.faulty_frames == limit && ctx_.fail_stream)
    ctx_.fail_stream(s, "every detection failed on " + std::to_string(limit) +
                            " frames in a row (the detector's errors are in the log); the "
                            "stream is stopped, the others go on");
}

void UpdateStage::refuse_commands(LiveStream& s) {
  Command c;
  while (s.commands.try_dequeue(c)) {
    if (c.kind == Command::Kind::Add) {
      give_back_places(s.target_count, ctx_.total_targets);
    }
    reply(c, false, c.id, "stream '" + s.params.id + "' has ended");
  }
}

void UpdateStage::run() {
  for (;;) {
    const uint32_t seen = ctx_.update_bell.epoch();
    bool worked = false;
    LiveStream* s = nullptr;
    while (ctx_.detected.try_dequeue(s)) {
      update(*s);
      worked = true;
    }
    const bool stopping = ctx_.stopping.load(std::memory_order_acquire);
    bool all_done = true;
    const auto list = ctx_.streams();
    for (auto& st : *list) {
      if (!st->update_done.load(std::memory_order_relaxed) &&
          st->predict_done.load(std::memory_order_acquire) &&
          !st->busy.load(std::memory_order_acquire)) {
        refuse_commands(*st);
        st->update_done.store(true, std::memory_order_release);
        ctx_.publish_bell.ring();
      }
      all_done = all_done && st->update_done.load(std::memory_order_relaxed);
    }
    if (all_done && stopping)
      return;
    if (!worked)
      ctx_.update_bell.wait(seen);
  }
}

} // namespace motiontrack::live

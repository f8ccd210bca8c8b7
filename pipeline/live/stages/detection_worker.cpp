#include "pipeline/live/stages/detection_worker.h"

#include <algorithm>

#include "pipeline/live/sources/frame_source.h" // thread_cpu_ns
#include "pipeline/mask/mask_segmenter.h"

namespace motiontrack::live {

void DetectionWorker::open(Detector& d) {
  const DetectorFrame grey = DetectorFrame::from(cv::Mat(240, 320, CV_8UC3, cv::Scalar(128)));
  const auto tmpl = d.make_template(grey, Box{140, 100, 40, 40});
  SearchRequest q;
  q.centre = q.window_centre = {160, 120};
  q.prior = {40, 40};
  q.crop_side = d.standard_crop_side(q.prior);
  d.detect(grey, *tmpl, q);
}

ObjectDetector& DetectionWorker::object_detector() {
  if (!object_detector_) {
    const auto& params = ctx_.params.object_detector;
    auto d = ctx_.params.object_detector_factory ? ctx_.params.object_detector_factory(params)
                                                 : ObjectDetector::create(params);
    d->detect(cv::Mat(240, 320, CV_8UC3, cv::Scalar(128)));
    object_detector_ = std::move(d);
  }
  return *object_detector_;
}

void DetectionWorker::run() {
  if (ctx_.objects_wanted) {
    try {
      object_detector();
    } catch (const std::exception& e) {
      ctx_.faults.record("object detector", e.what()); // and again on each use
    }
  }
  for (;;) {
    PipelineContext::Job job;
    ctx_.jobs.wait_dequeue(job);
    if (!job.stream)
      return;
    if (job.slot == PipelineContext::kFindObjects) {
      find_objects(job);
    } else {
      const int64_t cpu0 = thread_cpu_ns();
      detect_target(job);
      job.stream->detect_cpu_ns.fetch_add(thread_cpu_ns() - cpu0, std::memory_order_relaxed);
    }
    // acq_rel: this slot's write is visible to whoever sees the count reach
    // 0, and the last worker sees every other slot.
    if (job.packet->pending.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      ctx_.detected.enqueue(job.stream);
      ctx_.update_bell.ring();
    }
  }
}

// A detector that throws finds nothing this round: the targets coast on,
// none starts or is confirmed, and no round counts against them (no class
// was seen).
void DetectionWorker::find_objects(const PipelineContext::Job& job) {
  FramePacket& p = *job.packet;
  LiveStream& s = *job.stream;
  const int64_t t0 = steady_now_ns();
  try {
    for (const ObjectDetection& d : object_detector().detect(p.frame.bgr))
      if (std::find(s.object_classes.begin(), s.object_classes.end(), d.class_id) !=
          s.object_classes.end())
        p.objects.push_back({d.box, d.score, d.class_id});
  } catch (const std::exception& e) {
    p.objects.clear();
    ctx_.faults.record("object detector", e.what());
  }
  s.stage_time[int(Stage::Objects)].record_ns(elapsed_since(t0));
}

void DetectionWorker::detect_target(const PipelineContext::Job& job) {
  FramePacket& p = *job.packet;
  const StreamTracker& tr = *job.stream->tracker;
  Detection& det = p.detections[size_t(job.slot)];
  // A detection or a mask that throws is contained here: counted, and
  // the target coasts on its prediction this frame (confidence 0 is
  // below every θd) or goes without a mask.
  bool detected = true;
  try {
    det = search(detector_, tr.detector_frame(), tr.target_template(p.ids[size_t(job.slot)]),
                 p.requests[size_t(job.slot)]);
  } catch (const std::exception& e) {
    det = Detection{};
    detected = false;
    p.faulted.fetch_add(1, std::memory_order_relaxed); // ordered by `pending` in run()
    ctx_.faults.record("detector", e.what());
  }
  if (job.stream->params.masks && det.mask.empty() && detected) {
    try {
      MaskParams mp;
      mp.method = job.stream->params.mask_method;
      det.mask = segment_in_box(tr.detector_frame().bgr, det.box, mp);
    } catch (const std::exception& e) {
      det.mask = cv::Mat();
      ctx_.faults.record("mask", e.what());
    }
  }
}

} // namespace motiontrack::live

#include "pipeline/live/detection_worker.h"

#include "pipeline/mask_segmenter.h"

namespace motiontrack::live {

void DetectionWorker::run() {
  for (;;) {
    PipelineContext::Job job;
    ctx_.jobs.wait_dequeue(job);
    if (!job.stream)
      return;
    FramePacket& p = *job.packet;
    const StreamTracker& tr = *job.stream->tracker;
    Detection& det = p.detections[size_t(job.slot)];
    det = detector_.detect(tr.detector_frame(), tr.target_template(p.ids[size_t(job.slot)]),
                           p.requests[size_t(job.slot)]);
    if (job.stream->params.masks && det.mask.empty())
      det.mask = segment_in_box(tr.detector_frame().bgr, det.box);
    // acq_rel: this slot's write is visible to whoever sees the count reach
    // 0, and the last worker sees every other slot.
    if (p.pending.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      ctx_.detected.enqueue(job.stream);
      ctx_.update_bell.ring();
    }
  }
}

} // namespace motiontrack::live

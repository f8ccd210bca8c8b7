// A detection worker: takes detection jobs (one target of one stream's
// frame, or a whole frame for the object detector) from any stream, runs
// its own detector on the request the prediction stage planned, adds the
// mask when the stream wants masks, and hands the frame to the update
// stage when its last job is done.
//
// Reads: the packet's request and frame and the stream tracker's frame and
// template (read-only while the frame is in flight: the update stage waits
// for `pending`); writes: its own detection slot (or the packet's objects)
// only.
// Threading: N workers, each on its own thread with its own Detector and
// ObjectDetector (a network is not thread-safe); run() returns on the empty
// job that stop() sends each worker.
#pragma once

#include "pipeline/live/live_stream.h"

namespace motiontrack::live {

class DetectionWorker {
public:
  DetectionWorker(PipelineContext& ctx, Detector& detector) : ctx_(ctx), detector_(detector) {}
  // Makes a worker's detector ready before the pipeline starts: a network's
  // first inference allocates its layers and is several times slower than
  // the rest, so it is paid for here, not on a live stream's first frames
  // (which would otherwise be dropped while it runs).
  static void open(Detector& detector);
  void run();

private:
  void detect_target(const PipelineContext::Job& job);
  void find_objects(const PipelineContext::Job& job);
  // This worker's object detector, made (and its first inference paid
  // for) on first use; throws what its making threw.
  ObjectDetector& object_detector();

  PipelineContext& ctx_;
  Detector& detector_; // this worker's only
  std::unique_ptr<ObjectDetector> object_detector_;
};

} // namespace motiontrack::live

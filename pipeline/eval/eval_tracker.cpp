#include "pipeline/eval/eval_tracker.h"

#include <stdexcept>

#include <opencv2/tracking.hpp>

namespace motiontrack::eval {
namespace {

class MotionTrackAdapter final : public EvalTracker {
public:
  MotionTrackAdapter(const TrackerParams& p, std::shared_ptr<Detector> d)
      : tracker_(p, std::move(d)) {}

  int add(const cv::Mat& frame, const Box& box, double time) override {
    return tracker_.add_target(frame, box, time);
  }
  void remove(int id) override { tracker_.remove_target(id); }
  void set_initial_targets(const std::vector<Box>& boxes) override {
    tracker_.set_initial_targets(boxes);
  }
  std::map<int, StepOutput> step(const cv::Mat& frame, double time) override {
    std::map<int, StepOutput> out;
    for (const TargetResult& r : tracker_.process(frame, time).targets) {
      StepOutput s{r.box, std::nullopt, r.confidence, r.state == TrackState::Tracking};
      // Without MP, the "prediction" is the last output (moved by the camera
      // motion when MD is on): still a prediction worth scoring.
      s.predicted = r.predicted.centre();
      out.emplace(r.id, s);
    }
    return out;
  }

private:
  StreamTracker tracker_;
};

class OpenCvTrackers final : public EvalTracker {
public:
  explicit OpenCvTrackers(std::string kind) : kind_(std::move(kind)) {}

  int add(const cv::Mat& frame, const Box& box, double) override {
    cv::Ptr<cv::Tracker> t;
    if (kind_ == "csrt")
      t = cv::TrackerCSRT::create();
    else
      t = cv::TrackerKCF::create();
    const cv::Rect r(
        cv::Point(int(std::lround(box.x)), int(std::lround(box.y))),
        cv::Size(std::max(1, int(std::lround(box.w))), std::max(1, int(std::lround(box.h)))));
    t->init(frame, r);
    const int id = next_id_++;
    trackers_[id] = {t, box};
    return id;
  }
  void remove(int id) override { trackers_.erase(id); }
  std::map<int, StepOutput> step(const cv::Mat& frame, double) override {
    std::map<int, StepOutput> out;
    for (auto& [id, e] : trackers_) {
      cv::Rect r;
      if (e.tracker->update(frame, r))
        e.last = {double(r.x), double(r.y), double(r.width), double(r.height)};
      out[id] = {e.last, std::nullopt, 1.0}; // a lost peer keeps reporting its last box
    }
    return out;
  }

private:
  struct Entry {
    cv::Ptr<cv::Tracker> tracker;
    Box last;
  };
  std::string kind_;
  std::map<int, Entry> trackers_;
  int next_id_ = 1;
};

} // namespace

std::unique_ptr<EvalTracker> make_motiontrack(const TrackerParams& params,
                                              std::shared_ptr<Detector> detector) {
  return std::make_unique<MotionTrackAdapter>(params, std::move(detector));
}

std::unique_ptr<EvalTracker> make_opencv_tracker(const std::string& kind) {
  if (kind != "csrt" && kind != "kcf")
    throw std::invalid_argument("unknown OpenCV tracker '" + kind + "' (expected csrt or kcf)");
  return std::make_unique<OpenCvTrackers>(kind);
}

} // namespace motiontrack::eval

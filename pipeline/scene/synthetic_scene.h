// A built-in synthetic scene: several textured targets moving over a
// textured background under a shaking, panning camera, seeded, with exact
// ground truth. It lets the main job, the server's default config and the
// tests run on any machine with no files. Pure: frames are computed from
// (seed, index) with no I/O. The background is rendered lazily, tile by tile
// as the camera first sees it, so that a scene of any length is ready at
// once (a frame costs a few milliseconds more where the view reaches new
// tiles). frame() may be called from several threads.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/common/geometry.h"

namespace motiontrack {

struct SyntheticSceneParams {
  int width = 640, height = 480;
  int targets = 3;
  int frames = 150;
  uint32_t seed = 7;
  double shake_px = 6.0;     // camera shake amplitude (px, per frame jitter)
  double pan_px = 2.0;       // steady pan (px per frame)
  double target_speed = 5.0; // px per frame, in the world
};

class SyntheticScene {
public:
  explicit SyntheticScene(const SyntheticSceneParams& params);
  // The pixels of the background the scene allocates for these parameters
  // (the view plus room for the pan and shake): what a config must bound.
  static double world_pixels(const SyntheticSceneParams& params);
  // Its bound: 64 Mpx, about 190 MB of BGR.
  static constexpr double kMaxWorldPixels = 64e6;
  const SyntheticSceneParams& params() const { return params_; }
  // Frame `index` (BGR) and the targets' true boxes in it.
  cv::Mat frame(int index) const;
  // The same frame drawn into `out`, whose buffer is used again when it has
  // the frame's size and type (a pooled frame).
  void render(int index, cv::Mat& out) const;
  std::vector<Box> truth(int index) const;

private:
  struct Mover {
    cv::Point2d start, velocity;
    cv::Size size;
    double lane_top = 0, lane_bottom = 0; // the band of rows the target moves in
    cv::Mat texture;                      // the target's appearance
  };
  cv::Point2d camera_offset(int index) const;
  cv::Point2d shake_at(int index) const;
  cv::Point2d world_position(const Mover& m, int index) const;

  SyntheticSceneParams params_;
  class Background;                         // the world's tiles, rendered on first use
  std::shared_ptr<const Background> world_; // larger than the view; copies share it
  std::vector<Mover> movers_;
  std::vector<cv::Point2d> shake_;
};

} // namespace motiontrack

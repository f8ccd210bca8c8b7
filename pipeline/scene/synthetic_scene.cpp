#include "pipeline/scene/synthetic_scene.h"

#include <cmath>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

namespace motiontrack {
namespace {

// Multi-scale blurred noise plus random shapes: enough corners and texture
// for features, flow and the detector to have something real to work with.
// Used for the targets' own small textures.
cv::Mat make_texture(cv::RNG& rng, cv::Size size, int shapes) {
  cv::Mat acc(size, CV_32FC3, cv::Scalar::all(0));
  for (int octave = 0; octave < 4; ++octave) {
    const int cell = 4 << octave;
    cv::Mat small(std::max(2, size.height / cell), std::max(2, size.width / cell), CV_32FC3);
    rng.fill(small, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(255));
    cv::Mat up;
    cv::resize(small, up, size, 0, 0, cv::INTER_CUBIC);
    acc += up * (0.25);
  }
  cv::Mat out;
  acc.convertTo(out, CV_8UC3);
  for (int i = 0; i < shapes; ++i) {
    const cv::Point p(rng.uniform(0, size.width), rng.uniform(0, size.height));
    const cv::Scalar colour(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
    const int r = rng.uniform(3, std::max(4, std::min(size.width, size.height) / 12));
    if (i % 2)
      cv::circle(out, p, r, colour, cv::FILLED, cv::LINE_AA);
    else
      cv::rectangle(out, cv::Rect(p.x, p.y, r * 2, r), colour, cv::FILLED);
  }
  return out;
}

uint64_t mix(uint64_t x) { // splitmix64's finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

uint64_t hash_of(uint64_t seed, uint64_t a, int64_t x, int64_t y) {
  return mix(mix(mix(mix(seed) ^ a) ^ uint64_t(x)) ^ uint64_t(y));
}

} // namespace

// The background as a function of world position: four octaves of cubic
// value noise on lattices of 4, 8, 16 and 32 px (the coarse ones weighing
// more), whose lattice values are
// hashes of (seed, octave, cell), plus filled circles and rectangles
// scattered per 256 px block. Any tile can thus be rendered on its own and
// matches its neighbours. Tiles are cached once rendered.
class SyntheticScene::Background {
public:
  static constexpr int kTile = 128, kBlock = 256, kMaxShapeSide = 160;

  Background(uint32_t seed, cv::Size size) : seed_(seed), size_(size) {}
  cv::Size size() const { return size_; }

  // The pixels of `r` (inside the world).
  cv::Mat region(const cv::Rect& r) const {
    cv::Mat out(r.size(), CV_8UC3);
    const int tx0 = r.x / kTile, ty0 = r.y / kTile;
    const int tx1 = (r.br().x - 1) / kTile, ty1 = (r.br().y - 1) / kTile;
    for (int ty = ty0; ty <= ty1; ++ty)
      for (int tx = tx0; tx <= tx1; ++tx) {
        const cv::Rect tile_rect(tx * kTile, ty * kTile, kTile, kTile);
        const cv::Rect part = tile_rect & r;
        tile(tx, ty)(part - tile_rect.tl()).copyTo(out(part - r.tl()));
      }
    return out;
  }

private:
  const cv::Mat& tile(int tx, int ty) const {
    const int64_t key = int64_t(ty) << 32 | uint32_t(tx);
    {
      std::lock_guard lock(mu_);
      if (const auto it = tiles_.find(key); it != tiles_.end())
        return it->second;
    }
    cv::Mat t = render(cv::Rect(tx * kTile, ty * kTile, kTile, kTile));
    std::lock_guard lock(mu_);
    return tiles_.emplace(key, std::move(t)).first->second; // a racing twin is identical
  }

  cv::Mat render(const cv::Rect& r) const {
    cv::Mat acc(r.size(), CV_32FC3, cv::Scalar::all(0));
    for (int octave = 0; octave < 4; ++octave) {
      // Lattice point i sits at world x = (i + 0.5) · cell, which is where
      // cv::resize by the factor `cell` puts a source pixel's centre; two
      // cells of margin keep the cubic kernel's edge effects out of r.
      const int cell = 4 << octave;
      const int i0 = r.x / cell - 2, j0 = r.y / cell - 2;
      const int ni = r.width / cell + 5, nj = r.height / cell + 5;
      cv::Mat lattice(nj, ni, CV_32FC3);
      for (int j = 0; j < nj; ++j)
        for (int i = 0; i < ni; ++i) {
          const uint64_t h = hash_of(seed_, uint64_t(octave), i0 + i, j0 + j);
          lattice.at<cv::Vec3f>(j, i) =
              cv::Vec3f(float(h & 0xff), float((h >> 8) & 0xff), float((h >> 16) & 0xff));
        }
      cv::Mat up;
      cv::resize(lattice, up, {}, cell, cell, cv::INTER_CUBIC);
      // Coarse octaves weigh more: a texture a camera's encoder keeps (an
      // even weight would fill the view with 4 px noise that H.264 smears).
      acc +=
          up(cv::Rect(r.x - i0 * cell, r.y - j0 * cell, r.width, r.height)) * kOctaveWeight[octave];
    }
    cv::Mat out;
    acc.convertTo(out, CV_8UC3);
    // Shapes of this block and its neighbours, in one global order, drawn
    // shifted into the tile: the same pixels as drawing them on the whole.
    const int bx0 = (r.x - kMaxShapeSide) / kBlock - 1, bx1 = (r.br().x + kMaxShapeSide) / kBlock;
    const int by0 = (r.y - kMaxShapeSide) / kBlock - 1, by1 = (r.br().y + kMaxShapeSide) / kBlock;
    for (int by = by0; by <= by1; ++by)
      for (int bx = bx0; bx <= bx1; ++bx) {
        cv::RNG rng(hash_of(seed_, 0x5ba9e5, bx, by));
        const int n = rng.uniform(5, 11);
        for (int k = 0; k < n; ++k) {
          const cv::Point p(bx * kBlock + rng.uniform(0, kBlock) - r.x,
                            by * kBlock + rng.uniform(0, kBlock) - r.y);
          const cv::Scalar colour(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
          const int radius = rng.uniform(3, kMaxShapeSide / 2);
          if (k % 2)
            cv::circle(out, p, radius, colour, cv::FILLED, cv::LINE_AA);
          else
            cv::rectangle(out, cv::Rect(p.x, p.y, radius * 2, radius), colour, cv::FILLED);
        }
      }
    return out;
  }

  static constexpr float kOctaveWeight[4] = {0.1f, 0.2f, 0.3f, 0.4f};
  const uint64_t seed_;
  const cv::Size size_;
  mutable std::mutex mu_;
  mutable std::unordered_map<int64_t, cv::Mat> tiles_;
};

namespace {
// The camera pans one way for at most this many frames, then back (a
// triangle wave), so that a long or looping scene needs a bounded world.
// Scenes up to this long are unchanged by it.
constexpr int kPanFrames = 1000;

int pan_phase(int index) {
  const int t = index % (2 * kPanFrames);
  return t <= kPanFrames ? t : 2 * kPanFrames - t;
}
} // namespace

namespace {
double world_margin(const SyntheticSceneParams& p) {
  return p.shake_px * 4 + p.pan_px * std::min(p.frames, kPanFrames) + 64;
}
} // namespace

double SyntheticScene::world_pixels(const SyntheticSceneParams& p) {
  const double m = world_margin(p);
  return (p.width + 2 * m) * (p.height + 2 * m);
}

SyntheticScene::SyntheticScene(const SyntheticSceneParams& params) : params_(params) {
  if (world_pixels(params_) > kMaxWorldPixels)
    throw std::invalid_argument("synthetic scene: the world would be " +
                                std::to_string(int(world_pixels(params_) / 1e6)) +
                                " Mpx (at most 64): lower pan_px, shake_px or frames");
  cv::RNG rng(params_.seed);
  const int margin = int(world_margin(params_));
  world_ = std::make_shared<const Background>(
      params_.seed, cv::Size(params_.width + 2 * margin, params_.height + 2 * margin));
  for (int i = 0; i < params_.targets; ++i) {
    Mover m;
    // Each target moves in a horizontal lane of its own, so that none is
    // ever wholly hidden: its ground truth always shows what can be seen.
    const double lane = double(params_.height) / params_.targets;
    const int max_h = std::max(12, std::min(90, int(lane * 0.8)));
    m.size = {rng.uniform(36, 70), rng.uniform(std::min(36, max_h - 1), max_h)};
    m.lane_top = lane * i;
    m.lane_bottom = lane * (i + 1);
    m.start = {rng.uniform(0.2, 0.8) * params_.width, m.lane_top + rng.uniform(0.0, lane)};
    const double angle = rng.uniform(0.0, 2 * CV_PI);
    m.velocity = {params_.target_speed * std::cos(angle), params_.target_speed * std::sin(angle)};
    m.texture = make_texture(rng, m.size, 6);
    cv::rectangle(m.texture, cv::Rect({0, 0}, m.size), cv::Scalar(20 + 70 * i, 230, 255 - 60 * i),
                  3);
    movers_.push_back(m);
  }
  // Shake: a smoothed random walk, so neighbouring frames are correlated.
  cv::Point2d s(0, 0);
  for (int i = 0; i < std::min(params_.frames, 2 * kPanFrames) + 1; ++i) {
    s = s * 0.6 + cv::Point2d(rng.gaussian(params_.shake_px), rng.gaussian(params_.shake_px));
    shake_.push_back(s);
  }
}

cv::Point2d SyntheticScene::shake_at(int index) const {
  const int n = int(shake_.size());
  return shake_[index < 0 ? 0 : index < n ? index : index % n];
}

cv::Point2d SyntheticScene::camera_offset(int index) const {
  const int phase = pan_phase(std::max(0, index));
  const cv::Point2d shake = shake_at(index);
  return {params_.pan_px * phase + shake.x, 0.5 * params_.pan_px * phase + shake.y};
}

cv::Point2d SyntheticScene::world_position(const Mover& m, int index) const {
  // Targets bounce inside the view's extent (in the world, around the pan).
  auto bounce = [](double x, double lo, double hi) {
    const double span = hi - lo;
    double t = std::fmod(x - lo, 2 * span);
    if (t < 0)
      t += 2 * span;
    return lo + (t < span ? t : 2 * span - t);
  };
  const cv::Point2d cam = camera_offset(index) - shake_at(index);
  const double x =
      bounce(m.start.x + m.velocity.x * index, m.size.width, params_.width - 2.0 * m.size.width);
  const double y = bounce(m.start.y + m.velocity.y * index, m.lane_top,
                          std::max(m.lane_top + 1, m.lane_bottom - m.size.height));
  return cv::Point2d(x, y) + cam; // targets drift with the pan, not with the shake
}

cv::Mat SyntheticScene::frame(int index) const {
  cv::Mat out;
  render(index, out);
  return out;
}

void SyntheticScene::render(int index, cv::Mat& out) const {
  const int margin = (world_->size().width - params_.width) / 2;
  const cv::Point2d cam = camera_offset(index) + cv::Point2d(margin, margin);
  // Only the part of the world the view samples (plus 2 px for the
  // interpolation) is copied and drawn on: the same pixels as warping the
  // whole world, at a fraction of the memory traffic.
  const cv::Rect world_rect({}, world_->size());
  const cv::Rect view = cv::Rect(int(std::floor(cam.x)) - 2, int(std::floor(cam.y)) - 2,
                                 params_.width + 5, params_.height + 5) &
                        world_rect;
  cv::Mat canvas = world_->region(view);
  for (const Mover& m : movers_) {
    const cv::Point2d p = world_position(m, index) + cv::Point2d(margin, margin);
    const cv::Rect r(cv::Point(int(std::lround(p.x)), int(std::lround(p.y))), m.size);
    if ((r & world_rect) != r)
      continue; // (as before: a target partly outside the world is not drawn)
    const cv::Rect part = r & view;
    if (part.empty())
      continue;
    m.texture(part - r.tl()).copyTo(canvas(part - view.tl()));
  }
  const cv::Matx23d A(1, 0, -(cam.x - view.x), 0, 1, -(cam.y - view.y));
  cv::warpAffine(canvas, out, A, {params_.width, params_.height}, cv::INTER_LINEAR,
                 cv::BORDER_REFLECT);
}

std::vector<Box> SyntheticScene::truth(int index) const {
  std::vector<Box> boxes;
  const cv::Point2d cam = camera_offset(index);
  for (const Mover& m : movers_) {
    const cv::Point2d p = world_position(m, index);
    boxes.push_back({std::lround(p.x) - cam.x, std::lround(p.y) - cam.y, double(m.size.width),
                     double(m.size.height)});
  }
  return boxes;
}

} // namespace motiontrack

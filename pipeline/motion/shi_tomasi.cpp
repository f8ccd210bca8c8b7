#include "pipeline/motion/shi_tomasi.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace motiontrack {

namespace {

// BORDER_REFLECT_101 for a neighbour one step outside [0, n).
int mirror(int i, int n) {
  if (i < 0)
    return n > 1 ? 1 : 0;
  if (i >= n)
    return n > 1 ? n - 2 : 0;
  return i;
}

// out[x] = rows a, b and c of `image` (row offsets) summed at x.
void column_sums(const float* __restrict image, size_t a, size_t b, size_t c, int w,
                 float* __restrict out) {
  const float* __restrict ra = image + a;
  const float* __restrict rb = image + b;
  const float* __restrict rc = image + c;
  for (int x = 0; x < w; ++x)
    out[x] = ra[x] + rb[x] + rc[x];
}

// out[x] = the largest of in[x - 1], in[x], in[x + 1] (the ends: of the two).
void row_max3(const float* __restrict in, int w, float* __restrict out) {
  out[0] = std::max(in[0], in[1]);
  for (int x = 1; x < w - 1; ++x)
    out[x] = std::max(std::max(in[x - 1], in[x]), in[x + 1]);
  out[w - 1] = std::max(in[w - 2], in[w - 1]);
}

} // namespace

void ShiTomasiCorners::detect(const cv::Mat& grey, const cv::Mat& mask, int max_corners,
                              double quality, double min_distance,
                              std::vector<cv::Point2f>& corners) {
  CV_Assert(grey.type() == CV_8UC1);
  CV_Assert(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == grey.size()));
  corners.clear();
  const int w = grey.cols, h = grey.rows;
  if (w < 3 || h < 3)
    return; // no interior pixel: OpenCV finds none either
  const size_t n = size_t(w) * size_t(h);
  xx_.resize(n), xy_.resize(n), yy_.resize(n), eig_.resize(n);
  gradient_products(grey);
  least_eigenvalues(w, h);
  if (!threshold(mask, w, h, quality))
    return;
  local_maxima(mask, w, h);
  select(w, h, max_corners, min_distance, corners);
}

// Sobel gradients and their products (integers, exact in float: at
// most 1020^2, and their 3x3 sums below 2^24): the grey image in float
// first, then plain loops over rows the compiler vectorises, each row's two
// ends mirrored.
void ShiTomasiCorners::gradient_products(const cv::Mat& grey) {
  const int w = grey.cols, h = grey.rows;
  const size_t n = size_t(w) * size_t(h);
  pixels_.resize(n);
  for (int y = 0; y < h; ++y) {
    const uchar* __restrict in = grey.ptr<uchar>(y);
    float* __restrict out = &pixels_[size_t(y) * size_t(w)];
    for (int x = 0; x < w; ++x)
      out[x] = float(in[x]);
  }
  for (int y = 0; y < h; ++y) {
    const float* __restrict up = &pixels_[size_t(mirror(y - 1, h)) * size_t(w)];
    const float* __restrict mid = &pixels_[size_t(y) * size_t(w)];
    const float* __restrict down = &pixels_[size_t(mirror(y + 1, h)) * size_t(w)];
    float* __restrict pxx = &xx_[size_t(y) * size_t(w)];
    float* __restrict pxy = &xy_[size_t(y) * size_t(w)];
    float* __restrict pyy = &yy_[size_t(y) * size_t(w)];
    const auto at = [&](int x, int l, int r) {
      const float dx = (up[r] - up[l]) + 2 * (mid[r] - mid[l]) + (down[r] - down[l]);
      const float dy = (down[l] + 2 * down[x] + down[r]) - (up[l] + 2 * up[x] + up[r]);
      pxx[x] = dx * dx, pxy[x] = dx * dy, pyy[x] = dy * dy;
    };
    at(0, 1, 1);
    for (int x = 1; x < w - 1; ++x) {
      const float dx =
          (up[x + 1] - up[x - 1]) + 2 * (mid[x + 1] - mid[x - 1]) + (down[x + 1] - down[x - 1]);
      const float dy =
          (down[x - 1] + 2 * down[x] + down[x + 1]) - (up[x - 1] + 2 * up[x] + up[x + 1]);
      pxx[x] = dx * dx, pxy[x] = dx * dy, pyy[x] = dy * dy;
    }
    at(w - 1, w - 2, w - 2);
  }
}

// 3x3 block sums of the products (mirrored at the borders, as OpenCV's
// box filter does on its product image), then the least eigenvalue in
// float, as OpenCV computes it. OpenCV scales the gradients by
// 1 / (4 * 3 * 255) first; the same scale here, so that the values are its
// values (the threshold and order do not depend on it). The sums are exact
// in float (below 2^24).
void ShiTomasiCorners::least_eigenvalues(int w, int h) {
  const float s2 = float(1.0 / ((4.0 * 3.0 * 255.0) * (4.0 * 3.0 * 255.0)));
  vxx_.resize(size_t(w) + 2), vxy_.resize(size_t(w) + 2), vyy_.resize(size_t(w) + 2);
  for (int y = 0; y < h; ++y) {
    const size_t a = size_t(mirror(y - 1, h)) * size_t(w), b = size_t(y) * size_t(w),
                 c = size_t(mirror(y + 1, h)) * size_t(w);
    // Column sums at 1..w, mirrored copies at 0 and w + 1.
    float* __restrict vxx = vxx_.data();
    float* __restrict vxy = vxy_.data();
    float* __restrict vyy = vyy_.data();
    column_sums(xx_.data(), a, b, c, w, vxx + 1);
    column_sums(xy_.data(), a, b, c, w, vxy + 1);
    column_sums(yy_.data(), a, b, c, w, vyy + 1);
    vxx[0] = vxx[2], vxy[0] = vxy[2], vyy[0] = vyy[2];
    vxx[w + 1] = vxx[w - 1], vxy[w + 1] = vxy[w - 1], vyy[w + 1] = vyy[w - 1];
    float* __restrict e = &eig_[b];
    for (int x = 0; x < w; ++x) {
      const float p = (vxx[x] + vxx[x + 1] + vxx[x + 2]) * s2 * 0.5f;
      const float q = (vyy[x] + vyy[x + 1] + vyy[x + 2]) * s2 * 0.5f;
      const float r = (vxy[x] + vxy[x + 1] + vxy[x + 2]) * s2;
      e[x] = (p + q) - std::sqrt((p - q) * (p - q) + r * r);
    }
  }
}

// The threshold: quality x the best eigenvalue where the mask allows.
bool ShiTomasiCorners::threshold(const cv::Mat& mask, int w, int h, double quality) {
  const size_t n = size_t(w) * size_t(h);
  constexpr float kNone = -std::numeric_limits<float>::infinity();
  float best = kNone;
  for (int y = 0; y < h; ++y) {
    const float* __restrict e = &eig_[size_t(y) * size_t(w)];
    if (mask.empty()) {
      for (int x = 0; x < w; ++x)
        best = std::max(best, e[x]);
    } else {
      const uchar* __restrict m = mask.ptr<uchar>(y);
      for (int x = 0; x < w; ++x)
        best = std::max(best, m[x] ? e[x] : kNone);
    }
  }
  if (best == kNone)
    return false; // the mask allows nothing
  // Thresholded in place (OpenCV's THRESH_TOZERO).
  const float cut = float(double(best) * quality);
  float* __restrict all = eig_.data();
  for (size_t i = 0; i < n; ++i)
    all[i] = all[i] > cut ? all[i] : 0.f;
  return true;
}

// Local maxima of the thresholded map: where it equals its 3x3
// dilation (rows' maxima of three, then their maximum down the column),
// inside the one-pixel frame OpenCV leaves out.
void ShiTomasiCorners::local_maxima(const cv::Mat& mask, int w, int h) {
  const size_t n = size_t(w) * size_t(h);
  row_max_.resize(n);
  for (int y = 0; y < h; ++y)
    row_max3(&eig_[size_t(y) * size_t(w)], w, &row_max_[size_t(y) * size_t(w)]);
  candidates_.clear();
  for (int y = 1; y < h - 1; ++y) {
    const float* __restrict e = &eig_[size_t(y) * size_t(w)];
    const float* __restrict r0 = &row_max_[size_t(y - 1) * size_t(w)];
    const float* __restrict r1 = r0 + w;
    const float* __restrict r2 = r1 + w;
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
    for (int x = 1; x < w - 1; ++x) {
      const float v = e[x];
      if (v != 0.f && v == std::max(std::max(r0[x], r1[x]), r2[x]) && (!m || m[x]))
        candidates_.emplace_back(v, y * w + x);
    }
  }
  std::sort(candidates_.begin(), candidates_.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second > b.second;
  });
}

// Strongest first, none within min_distance of one already taken (a
// grid of min_distance cells: only the 3x3 cells around are looked at).
void ShiTomasiCorners::select(int w, int h, int max_corners, double min_distance,
                              std::vector<cv::Point2f>& corners) {
  const auto take = [&](int index) {
    corners.emplace_back(float(index % w), float(index / w));
    return max_corners > 0 && int(corners.size()) == max_corners;
  };
  if (min_distance < 1) {
    for (const auto& c : candidates_)
      if (take(c.second))
        break;
    return;
  }
  const int cell = cvRound(min_distance); // as OpenCV rounds it (half to even)
  const int gw = (w + cell - 1) / cell, gh = (h + cell - 1) / cell;
  grid_.resize(size_t(gw) * size_t(gh));
  for (auto& g : grid_)
    g.clear();
  const double d2 = min_distance * min_distance;
  for (const auto& c : candidates_) {
    const int x = c.second % w, y = c.second / w;
    const int cx = x / cell, cy = y / cell;
    bool good = true;
    for (int gy = std::max(cy - 1, 0); gy <= std::min(cy + 1, gh - 1) && good; ++gy)
      for (int gx = std::max(cx - 1, 0); gx <= std::min(cx + 1, gw - 1) && good; ++gx)
        for (const cv::Point2i& p : grid_[size_t(gy) * size_t(gw) + size_t(gx)]) {
          const double dx = x - p.x, dy = y - p.y;
          if (dx * dx + dy * dy < d2) {
            good = false;
            break;
          }
        }
    if (!good)
      continue;
    grid_[size_t(cy) * size_t(gw) + size_t(cx)].emplace_back(x, y);
    if (take(c.second))
      break;
  }
}

} // namespace motiontrack

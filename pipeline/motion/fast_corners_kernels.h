// Internals of FastCorners, shared by its portable and AVX2 files. Plain C
// types only: fast_corners_avx2.cpp must not include a library header.
#pragma once

namespace motiontrack::fast_corners_detail {

// The circle of radius 3, in order round it: (dx, dy) of pixel k.
constexpr int kCircle[16][2] = {{0, -3}, {1, -3},  {2, -2},  {3, -1}, {3, 0},  {3, 1},
                                {2, 2},  {1, 3},   {0, 3},   {-1, 3}, {-2, 2}, {-3, 1},
                                {-3, 0}, {-3, -1}, {-2, -2}, {-1, -3}};

// The score of the pixel at p (at least 3 pixels from every edge; `stride`
// bytes a row): the largest of the 16 arcs of 9 of the least difference
// along the arc, the circle darker or brighter; less one when above
// `threshold` (a corner), else 0.
inline unsigned char fast_score(const unsigned char* p, long stride, int threshold) {
  int darker[16], brighter[16];
  for (int k = 0; k < 16; ++k) {
    const int d = int(p[0]) - int(p[kCircle[k][0] + kCircle[k][1] * stride]);
    darker[k] = d > 0 ? d : 0;
    brighter[k] = d < 0 ? -d : 0;
  }
  int best = 0;
  for (int k = 0; k < 16; ++k) {
    int lo_dark = 255, lo_bright = 255;
    for (int i = 0; i < 9; ++i) {
      const int j = (k + i) & 15;
      lo_dark = darker[j] < lo_dark ? darker[j] : lo_dark;
      lo_bright = brighter[j] < lo_bright ? brighter[j] : lo_bright;
    }
    best = lo_dark > best ? lo_dark : best;
    best = lo_bright > best ? lo_bright : best;
  }
  return best > threshold ? (unsigned char)(best - 1) : 0;
}

// fast_score of pixels [0, n) of a row from p, into out, when n >= 32;
// returns how many it did (n, or 0 for a shorter row). Needs AVX2: call it
// only after checking.
int fast_scores_avx2(const unsigned char* p, long stride, int threshold, int n, unsigned char* out);

} // namespace motiontrack::fast_corners_detail

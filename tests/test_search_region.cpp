#include "pipeline/detect/search_region.h"

#include <gtest/gtest.h>

namespace motiontrack {
namespace {

TEST(SearchRegion, ScaleFactorFollowsSigmoidOfSpeed) {
  EXPECT_DOUBLE_EQ(search_scale_factor(4.0, 4.0), 2.0); // |v| = θv: k = 1 + 2·0.5
  EXPECT_NEAR(search_scale_factor(0.0, 4.0), 1.0 + 2.0 / (1.0 + std::exp(4.0)), 1e-12);
  EXPECT_NEAR(search_scale_factor(100.0, 4.0), 3.0, 1e-9); // fast: k → 3
  EXPECT_NEAR(search_scale_factor(-100.0, 4.0), 1.0, 1e-9);
  EXPECT_LT(search_scale_factor(3.0, 4.0), search_scale_factor(5.0, 4.0));
}

TEST(SearchRegion, SideIsKTimesContextPaddedSize) {
  // w = 30, h = 10: p = 20, sqrt((30+20)(10+20)) = sqrt(1500).
  EXPECT_NEAR(context_side(30, 10), std::sqrt(1500.0), 1e-12);
  EXPECT_NEAR(search_region_side(30, 10, 4.0, 4.0), 2.0 * std::sqrt(1500.0), 1e-12);
  // A square target: S = k·2w.
  EXPECT_NEAR(search_region_side(50, 50, 1e3, 4.0), 3.0 * 100.0, 1e-9);
}

} // namespace
} // namespace motiontrack

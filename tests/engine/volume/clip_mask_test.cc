// Pixel selection of the fan mask: edges at whole pixels stay there despite tan()'s
// last-bit error, and fractional edges are untouched.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/volume/clip_mask.h"

namespace skinmap {
namespace {

// The SonixRP TRUS fan of PLUS's configs on an 820x616 frame.
FanMask trus_fan(double origin_x) {
  FanMask fan;
  fan.enabled = true;
  fan.angle_left_deg = -45;
  fan.angle_right_deg = 45;
  fan.origin_x = origin_x;
  fan.origin_y = 20;
  fan.radius_start = 120;
  fan.radius_stop = 360;
  return fan;
}

TEST(ClipMask, FortyFiveDegreeFanEdgesAreWholePixelsAndSymmetric) {
  const ClipMask m = make_clip_mask(820, 616, {}, trus_fan(380));
  int checked = 0;
  // Rows past the start radius (one span) whose edges are the fan lines, not the arc.
  for (int row = 141; row < 270; ++row) {
    const RowSpans& r = m.rows[static_cast<std::size_t>(row)];
    ASSERT_EQ(r.count, 1) << "row " << row;
    const int depth = row - 20;
    // One pixel inside the lines x = 380 -+ depth.
    EXPECT_EQ(r.spans[0].begin, 381 - depth) << "row " << row;
    EXPECT_EQ(r.spans[0].end, 379 + depth) << "row " << row;
    ++checked;
  }
  EXPECT_EQ(checked, 129);
}

TEST(ClipMask, FractionalFanEdgesRoundAsBefore) {
  // Origin 380.4: the lines sit 0.4 pixel off the grid, far outside the tolerance.
  const ClipMask m = make_clip_mask(820, 616, {}, trus_fan(380.4));
  for (int row = 141; row < 270; ++row) {
    const RowSpans& r = m.rows[static_cast<std::size_t>(row)];
    ASSERT_EQ(r.count, 1) << "row " << row;
    const int depth = row - 20;
    EXPECT_EQ(r.spans[0].begin, static_cast<int>(std::ceil(381.4 - depth))) << "row " << row;
    EXPECT_EQ(r.spans[0].end, static_cast<int>(std::floor(379.4 + depth))) << "row " << row;
  }
}

}  // namespace
}  // namespace skinmap

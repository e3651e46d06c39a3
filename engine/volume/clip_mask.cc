#include "engine/volume/clip_mask.h"

#include <algorithm>
#include <cmath>

namespace skinmap {

void clip_extent(const ClipRectangle& clip, int width, int height, int extent[4]) {
  if (clip.whole_image()) {
    extent[0] = 0;
    extent[1] = width - 1;
    extent[2] = 0;
    extent[3] = height - 1;
    return;
  }
  extent[0] = std::max(0, clip.x);
  extent[1] = std::min(width - 1, clip.x + clip.width);
  extent[2] = std::max(0, clip.y);
  extent[3] = std::min(height - 1, clip.y + clip.height);
}

std::int64_t ClipMask::pixel_count() const {
  std::int64_t n = 0;
  for (const RowSpans& r : rows)
    for (int s = 0; s < r.count; ++s) n += std::max(0, r.spans[s].end - r.spans[s].begin + 1);
  return n;
}

bool ClipMask::contains(int x, int y) const {
  if (y < 0 || y >= height) return false;
  const RowSpans& r = rows[static_cast<std::size_t>(y)];
  for (int s = 0; s < r.count; ++s)
    if (x >= r.spans[s].begin && x <= r.spans[s].end) return true;
  return false;
}

namespace {

// Fan edges fall on whole pixels for round angles (tan 45 deg = 1), but tan(pi/4) in
// double is 1 - 2^-53, so tan * y + x0 lands a few 1e-14 off the integer and a plain
// ceil moved the left edge of a +-45 deg fan one pixel inwards on rows 149..209 (the
// right edge, rounding the other way, was exact): an asymmetric fan, and 0.13% of the
// PLUS LN_MEAN reference off by more than 2. PLUS's references keep the whole-pixel
// edge, so values this close to an integer count as that integer.
constexpr double kEdgeTolerance = 1e-9;  // pixels; far below any real edge position error
int ceil_int(double v) { return static_cast<int>(std::ceil(v - kEdgeTolerance)); }
int floor_int(double v) { return static_cast<int>(std::floor(v + kEdgeTolerance)); }

}  // namespace

ClipMask make_clip_mask(int width, int height, const ClipRectangle& clip, const FanMask& fan) {
  ClipMask mask;
  mask.width = width;
  mask.height = height;
  mask.rows.resize(static_cast<std::size_t>(std::max(0, height)));
  int ext[4];
  clip_extent(clip, width, height, ext);

  constexpr double kPi = 3.14159265358979323846;
  double tan_left = std::tan(fan.angle_left_deg * kPi / 180.0);
  double tan_right = std::tan(fan.angle_right_deg * kPi / 180.0);
  if (tan_left > tan_right) std::swap(tan_left, tan_right);
  // PLUS treats two zero angles as "no fan", whatever the radii say.
  const bool fan_on = fan.enabled && (tan_left != 0.0 || tan_right != 0.0);

  for (int row = 0; row < height; ++row) {
    RowSpans& out = mask.rows[static_cast<std::size_t>(row)];
    if (row < ext[2] || row > ext[3]) continue;
    int xs = 0;
    int xe = width - 1;
    bool skip_middle = false;
    int skip_start = 0;
    int skip_end = -1;
    if (fan_on) {
      const double y = row - fan.origin_y;
      // The edges stay one pixel inside the fan lines and arcs, as in IGSIO.
      xs = std::max(xs, ceil_int(tan_left * y + fan.origin_x + 1));
      xe = std::min(xe, floor_int(tan_right * y + fan.origin_x - 1));
      const double squared_depth = y * y;
      double dx_stop = fan.radius_stop * fan.radius_stop - squared_depth;
      if (dx_stop < 0) {
        continue;
      }
      dx_stop = std::sqrt(dx_stop);
      xs = std::max(xs, ceil_int(fan.origin_x - dx_stop + 1));
      xe = std::min(xe, floor_int(fan.origin_x + dx_stop - 1));
      const double dx_start = fan.radius_start * fan.radius_start - squared_depth;
      if (dx_start > 0) {
        const double d = std::sqrt(dx_start);
        skip_start = ceil_int(fan.origin_x - d + 1);
        skip_end = floor_int(fan.origin_x + d - 1);
        skip_middle = true;
      }
    }
    xs = std::max(xs, ext[0]);
    xe = std::min(xe, ext[1]);
    if (xs > xe) continue;
    if (skip_middle) {
      // A skipped middle that reaches past either end only shortens the span.
      if (skip_start < xs) {
        xs = std::max(xs, skip_end + 1);
        skip_middle = false;
      } else if (skip_end > xe) {
        xe = std::min(xe, skip_start - 1);
        skip_middle = false;
      }
      if (xs > xe) continue;
    }
    if (skip_middle) {
      if (skip_start - 1 >= xs) out.spans[out.count++] = {xs, skip_start - 1};
      if (xe >= skip_end + 1) out.spans[out.count++] = {skip_end + 1, xe};
    } else {
      out.spans[out.count++] = {xs, xe};
    }
  }
  return mask;
}

}  // namespace skinmap

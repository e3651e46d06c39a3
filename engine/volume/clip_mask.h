// Which pixels of a frame are compounded: the clip rectangle and the fan sector,
// reduced to at most two column spans per row. Computed once per frame size, since
// neither depends on the pose. Follows IGSIO's pixel rules (rounding of the fan edges,
// inclusive clip end) so PLUS configs select the same pixels; an edge within 1e-9 px of
// a whole pixel is that pixel (tan(45 deg) is not 1 in double). Plain value.
#pragma once

#include <vector>

#include "engine/volume/reconstruction_options.h"

namespace skinmap {

struct PixelSpan {
  int begin = 0;  // first column
  int end = -1;   // last column (inclusive); end < begin means empty
};

struct RowSpans {
  PixelSpan spans[2];
  int count = 0;
};

struct ClipMask {
  int width = 0;
  int height = 0;
  std::vector<RowSpans> rows;  // one per image row

  std::int64_t pixel_count() const;
  bool contains(int x, int y) const;
};

// The inclusive clip extent [x0, x1] x [y0, y1] (PLUS's GetClipExtent).
void clip_extent(const ClipRectangle& clip, int width, int height, int extent[4]);

ClipMask make_clip_mask(int width, int height, const ClipRectangle& clip, const FanMask& fan);

}  // namespace skinmap

// Filling voxels no frame hit (holes), from the hit voxels around them.
//
// Both methods read only the compounded (unfilled) values, so the result does not
// depend on the order voxels are visited, and threads split the volume into z slabs:
// identical output for any thread count.
//  - kStick reproduces IGSIO's STICK filter: 13 line directions, the best line (by
//    1 / length) whose two ends hit within stick_length voxels, value interpolated
//    between them; from distance maps rather than a search (stick_fill.h).
//  - kBoxAverage: the mean of the hit voxels in a kernel_size^3 box, when more than
//    min_support of the box is hit; separable running sums, so the cost does not grow
//    with the kernel.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/core/progress.h"
#include "engine/volume/reconstruction_options.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

struct HoleFillResult {
  std::int64_t holes = 0;   // voxels with weight 0 before filling
  std::int64_t filled = 0;  // holes given a value
};

// voxels: grey values on `grid`; hit: non-zero where a frame contributed. Holes that
// get a value are written into `voxels` and marked in `hit` only if `mark_filled`.
HoleFillResult fill_holes(const VolumeGrid& grid, std::vector<std::uint8_t>& voxels,
                          const std::vector<std::uint8_t>& hit, const HoleFillOptions& options, int threads,
                          Progress& progress);

// hit mask from a weight channel (1 where weight > 0).
std::vector<std::uint8_t> hit_mask(const std::vector<float>& weight);

}  // namespace skinmap

// A proof, kept up frame by frame, that no voxel has received more than a given number
// of nearest-neighbour pixels. The Compounder packs an NN mean voxel's pixel count and
// pixel sum into one 32-bit integer while this bound allows it (half the memory traffic
// of two floats), and widens to floats before the first frame that could overflow it:
// nothing ever saturates or wraps.
//
// Per frame: the most pixels the frame can round into any one voxel (from its pixel
// steps alone), added to every block of 8x8x8 voxels the frame's rectangle can reach.
// The bound is the largest block total; blocks keep it local, since a freehand sweep
// passes any one place only a few times however many frames it has.
#pragma once

#include <cstdint>
#include <vector>

namespace skinmap {

// Upper bound on the pixels (x, y) of a width x height frame whose voxel position
// origin + x * step_x + y * step_y (voxel units, any origin) rounds to one voxel.
// Exact integer positions (32.32 fixed point) obey the same bound: it is found from
// two of the three voxel slabs, whose intersection is a parallelogram in the frame.
std::int64_t most_pixels_per_voxel(const double step_x[3], const double step_y[3], int width, int height);

class PixelCountBound {
 public:
  static constexpr int kBlock = 8;  // voxels per block edge

  explicit PixelCountBound(const int dims[3]);

  // Adds a frame whose pixel (x, y), x < width, y < height, lies at voxel position
  // origin + x * step_x + y * step_y and puts at most `pixels_per_voxel` pixels into one
  // voxel; returns the new largest block total.
  std::int64_t add(const double origin[3], const double step_x[3], const double step_y[3], int width, int height,
                   std::int64_t pixels_per_voxel);

  std::int64_t most() const { return most_; }

 private:
  int dims_[3];
  int blocks_[3];
  std::vector<std::int64_t> totals_;
  std::int64_t most_ = 0;
};

}  // namespace skinmap

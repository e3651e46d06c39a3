// Settings of a freehand reconstruction (what PLUS calls the VolumeReconstruction
// element). check() names the first bad field so a CLI or config reader can say which
// setting to change. Plain value.
#pragma once

#include <cstdint>
#include <string>

namespace skinmap {

enum class Interpolation {
  kNearestNeighbor,  // each pixel goes to the voxel nearest its centre
  kLinear,           // each pixel is spread over its 8 neighbour voxels by trilinear weights
};

enum class Compounding {
  kMean,     // weighted mean of every contribution
  kMaximum,  // brightest contribution
  kLatest,   // last frame wins
};

// How contributions are accumulated.
enum class Arithmetic {
  // 32-bit float sums and weights: the exact (weighted) mean, never saturates. Default.
  kExact,
  // IGSIO's arithmetic: 14-bit fixed-point pixel positions, a running uint8 mean with a
  // 16-bit accumulation buffer (which saturates). Only for comparing with PLUS/IGSIO
  // reference volumes; see leave the default otherwise.
  kIgsioCompatible,
};

// Pixels outside this rectangle are ignored. Like PLUS, the rectangle is inclusive of
// column x + width and row y + height (clamped to the image), which is how PLUS's
// configs and reference volumes were made.
struct ClipRectangle {
  int x = 0;
  int y = 0;
  int width = 0;   // 0: the whole image
  int height = 0;  // 0: the whole image
  bool whole_image() const { return width <= 0 || height <= 0; }
};

// A sector mask for curvilinear probes, in pixels (PLUS FanAnglesDeg, FanOriginPixel,
// FanRadiusStartPixel, FanRadiusStopPixel). Angles are from the image's +y (depth) axis.
struct FanMask {
  bool enabled = false;
  double angle_left_deg = 0.0;
  double angle_right_deg = 0.0;
  double origin_x = 0.0;
  double origin_y = 0.0;
  double radius_start = 0.0;
  double radius_stop = 1e9;
};

enum class HoleFillMethod {
  kNone,
  // IGSIO's STICK: interpolate along the best of 13 lines through the hole between the
  // nearest hit voxels on both sides, within stick_length voxels.
  kStick,
  // Mean of the hit voxels in a kernel_size^3 box, when at least min_support of the box
  // was hit (IGSIO's NEAREST_NEIGHBOR/GAUSSIAN family, with a flat kernel).
  kBoxAverage,
};

struct HoleFillOptions {
  HoleFillMethod method = HoleFillMethod::kNone;
  int stick_length = 9;      // kStick: longest stick, in voxels, including both ends
  int sticks_to_use = 1;     // kStick: how many of the best sticks are averaged
  int kernel_size = 3;       // kBoxAverage: odd box side, voxels
  double min_support = 0.0;  // kBoxAverage: fraction of the box that must be hit, [0, 1)
};

struct ReconstructionOptions {
  // Isotropic output spacing in mm; 0 takes the mean pixel size of the first frame.
  double spacing_mm = 0.0;
  Interpolation interpolation = Interpolation::kNearestNeighbor;
  Compounding compounding = Compounding::kMean;
  Arithmetic arithmetic = Arithmetic::kExact;
  ClipRectangle clip;
  FanMask fan;
  HoleFillOptions fill;
  // Worker threads for compounding and hole filling. The result does not depend on it.
  int threads = 1;
  // Accumulator memory above this fails before allocating (Error kLimitExceeded).
  std::uint64_t max_memory_bytes = std::uint64_t{2} << 30;

  // Empty when valid, else "field: reason".
  std::string check() const;
};

const char* to_string(Interpolation value);
const char* to_string(Compounding value);
const char* to_string(HoleFillMethod value);

}  // namespace skinmap

// Freehand compounding: pastes tracked 2-D frames into a voxel grid, one frame at a
// time, so a session is never held decoded.
//
// Splatting is pixel-driven (each selected pixel goes to its nearest voxel, or is spread
// over its 8 neighbours with trilinear weights) like PLUS/IGSIO, with the same pixel
// selection and grid, so PLUS configs give comparable volumes. Rows are walked as runs
// of pixels sharing a voxel cell (row_runs.h, 32.32 fixed-point positions): NN adds a
// run's prefix-summed pixels in one update, linear gathers a run's 8 corner sums in
// registers. On fine grids (NN runs under 4 pixels, e.g. 0.2 mm on 0.085 mm pixels)
// finding run ends costs more than computing each pixel's voxel, so NN mean finds the
// same runs pixel by pixel without branches, on the row's pixels clipped to the
// thread's box. Exact mean updates are buffered and applied in a prefetching loop that
// runs a few hundred updates behind the walk across row ends, in the order they were
// made (so each voxel's float sums are unchanged); other modes prefetch accumulator
// cells a few rows ahead. At 0.2 mm the accumulator lines a frame touches (~27k of
// 64 B on the spine sweep, fresh for every frame) make that loop memory-bound.
//
// Accumulators: per voxel a float value channel and a float weight channel (8 bytes),
// so nothing saturates however many pixels land in a voxel (IGSIO's 16-bit buffer
// saturates after 255 pixel-equivalents). Exact NN mean on fine grids instead packs a
// voxel's pixel count and sum into one integer (4 bytes, half the lines a frame
// touches; packed_runs.h walks rows into it, with AVX-512 where the CPU has it) while
// pixel_count_bound.h proves no count can pass 4095, and converts to the float pairs
// before a frame that could: the same exact sums, so the same bits either way. Arithmetic::kIgsioCompatible instead
// reproduces IGSIO's running uint8 mean, 16-bit buffer and 14-bit fixed-point positions,
// for peer checks against PLUS reference volumes.
//
// Threads: each frame is split into slabs of the volume along the axis most parallel to
// the frame; a voxel is only ever written by the thread owning its slab, in frame, row,
// column order. The result is therefore byte-identical for any thread count.
//
// Memory: memory_bytes(grid) = 9 bytes per voxel (two float channels and the uint8
// output; packed, 4 of the 8 are touched), checked against options.max_memory_bytes
// before allocating.
//
// Thread-safety: a Compounder is used from one thread; it runs its own workers.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "engine/volume/clip_mask.h"
#include "engine/volume/reconstruction_options.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

struct CompoundedVolume {
  VolumeGrid grid;
  std::vector<std::uint8_t> voxels;  // grey value; 0 where no pixel contributed
  std::vector<float> weight;         // summed interpolation weight (pixels for NN); 0 = hole
  std::int64_t voxels_hit = 0;
  // Voxels whose IGSIO-compatible 16-bit accumulator reached its maximum (always 0 in
  // exact arithmetic, which cannot saturate).
  std::int64_t saturated_voxels = 0;
  // Accumulator bytes per voxel at the end: 4 while NN mean's packed (count, sum) was
  // proven not to overflow, else 8 (float pairs).
  int accumulator_bytes_per_voxel = 8;
};

class Compounder {
 public:
  // Throws Error(kInvalidArgument) for bad options or an empty grid, and
  // Error(kLimitExceeded) when memory_bytes(grid) exceeds options.max_memory_bytes.
  Compounder(const VolumeGrid& grid, const ReconstructionOptions& options, int width, int height);
  ~Compounder();
  Compounder(const Compounder&) = delete;
  Compounder& operator=(const Compounder&) = delete;

  // pixels: width*height uint8, row-major. reference_from_pixel maps (column, row, 0, 1)
  // to the grid's world frame in mm.
  void add_frame(const std::uint8_t* pixels, const Eigen::Matrix4d& reference_from_pixel);
  std::int64_t frames_added() const;
  const ClipMask& mask() const;

  // Converts the accumulators to grey values; the Compounder is spent afterwards.
  CompoundedVolume finish();

  static std::uint64_t memory_bytes(const VolumeGrid& grid);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinmap

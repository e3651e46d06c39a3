// Nearest-neighbour mean on fine grids (runs of a few pixels per voxel): one image row
// cut into runs of pixels that round to one voxel, for accumulators that pack a voxel's
// pixel count and sum into one integer (count << kPackedCountShift | sum).
//
// Runs are recorded as (voxel, start) where start is a running total of packed pixels
// (1 << kPackedCountShift | grey) before the run's first pixel, continued across rows:
// run k adds start[k + 1] - start[k] to its voxel (mod 2^32, exact). Integer sums do not
// depend on how pixels are grouped or ordered, so a run cut in two changes nothing.
//
// The walk is per pixel without branches; on CPUs with AVX-512 (checked at run time,
// the build itself targets none) 16 pixels at a time.
#pragma once

#include <cstddef>
#include <cstdint>

namespace skinmap {

constexpr int kPackedCountShift = 20;
constexpr std::uint32_t kPackedPixel = std::uint32_t{1} << kPackedCountShift;

// A row of pixels: pixel x (0 <= x < count) has 32.32 fixed-point voxel position
// q[a] + x * step[a] (already shifted by half a voxel, so the voxel is the floor) and
// lies in the grid; its voxel index is cell[2] * nxy + cell[1] * nx + cell[0], below 2^32.
struct PackedRow {
  const std::uint8_t* pixels = nullptr;
  int count = 0;
  std::int64_t q[3] = {0, 0, 0};
  std::int64_t step[3] = {0, 0, 0};
  std::uint32_t nx = 0;
  std::uint32_t nxy = 0;
};

// Appends the row's runs to voxel[] and start[] (room for count + 16 entries each) and
// advances `running`; returns how many runs were appended.
using PackedRowWalk = std::size_t (*)(const PackedRow& row, std::uint32_t* voxel, std::uint32_t* start,
                                      std::uint32_t& running);

std::size_t walk_packed_row_scalar(const PackedRow& row, std::uint32_t* voxel, std::uint32_t* start,
                                   std::uint32_t& running);
// The AVX-512 walk, or nullptr where the CPU (or compiler) has none.
PackedRowWalk packed_row_walk_avx512();
// The fastest walk this CPU runs.
PackedRowWalk packed_row_walk();

// Turns n packed voxels into grey values (the mean, rounded; 0 where no pixel) and, in
// place, float weights (the pixel count) read through the same storage; returns how many
// voxels had pixels. The float division and rounding equal those of float (sum, count)
// pairs, since both are the same exact integers. AVX-512 where the CPU has it.
std::int64_t finish_packed_voxels(float* packed, std::uint8_t* grey, std::size_t n);
std::int64_t finish_packed_voxels_scalar(float* packed, std::uint8_t* grey, std::size_t n);

}  // namespace skinmap

// IGSIO's STICK hole filling, computed from distance maps instead of searching.
//
// For each of IGSIO's 13 line directions and both senses, the distance from every
// voxel to the nearest hit voxel along that line (capped at stick_length - 1) follows
// from its neighbour's by one compare, slice by slice, so a hole's 13 sticks are 26
// table look-ups. The volume is done in blocks of z slices (with a halo of
// stick_length slices for the distances), so the extra memory is a few tens of MB
// whatever the volume size. Output is byte-identical to IGSIO's per-voxel search
// (same weights, ties and rounding), and to itself for any thread count: every hole
// reads only hit voxels, which no thread writes.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/volume/reconstruction_options.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

// Writes filled holes into `voxels` (hit == 0 there); returns how many were filled.
std::int64_t fill_sticks(const VolumeGrid& grid, std::vector<std::uint8_t>& voxels,
                         const std::vector<std::uint8_t>& hit, const HoleFillOptions& options, int threads);

}  // namespace skinmap

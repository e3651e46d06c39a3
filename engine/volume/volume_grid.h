// The output lattice of a reconstruction: where voxel (i, j, k) lies in the world
// (reference) frame. x varies fastest in every buffer laid out on a VolumeGrid.
// Plain value; thread-safe to read.
#pragma once

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "engine/io/metaimage.h"

namespace skinmap {

struct VolumeGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();        // world position of voxel (0,0,0), mm
  Eigen::Vector3d spacing = Eigen::Vector3d::Ones();       // mm between voxel centres
  std::array<int, 3> dims{0, 0, 0};
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // columns: volume axes in world

  std::int64_t voxel_count() const {
    return static_cast<std::int64_t>(dims[0]) * dims[1] * dims[2];
  }
  std::int64_t index(int i, int j, int k) const {
    return (static_cast<std::int64_t>(k) * dims[1] + j) * dims[0] + i;
  }
  // world = origin + direction * diag(spacing) * voxel
  Eigen::Matrix4d world_from_voxel() const;
  Eigen::Matrix4d voxel_from_world() const;
};

// A Volume8 with the grid's placement and the given voxels (moved in).
Volume8 make_volume8(const VolumeGrid& grid, std::vector<std::uint8_t> voxels);
VolumeGrid grid_of(const Volume8& volume);

}  // namespace skinmap

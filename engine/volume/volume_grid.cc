#include "engine/volume/volume_grid.h"

#include <Eigen/LU>

namespace skinmap {

Eigen::Matrix4d VolumeGrid::world_from_voxel() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = direction * spacing.asDiagonal();
  m.topRightCorner<3, 1>() = origin;
  return m;
}

Eigen::Matrix4d VolumeGrid::voxel_from_world() const {
  // The direction is orthonormal in every grid we build, but a user-given one may
  // not be exactly so; a general inverse keeps the two functions consistent.
  return world_from_voxel().inverse();
}

Volume8 make_volume8(const VolumeGrid& grid, std::vector<std::uint8_t> voxels) {
  Volume8 v;
  v.dims = grid.dims;
  for (int a = 0; a < 3; ++a) {
    v.spacing[a] = grid.spacing[a];
    v.offset[a] = grid.origin[a];
    for (int b = 0; b < 3; ++b) v.direction[a * 3 + b] = grid.direction(a, b);
  }
  v.voxels = std::move(voxels);
  return v;
}

VolumeGrid grid_of(const Volume8& volume) {
  VolumeGrid g;
  g.dims = volume.dims;
  for (int a = 0; a < 3; ++a) {
    g.spacing[a] = volume.spacing[a];
    g.origin[a] = volume.offset[a];
    for (int b = 0; b < 3; ++b) g.direction(a, b) = volume.direction[a * 3 + b];
  }
  return g;
}

}  // namespace skinmap

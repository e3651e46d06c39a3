#include "server/volume_reframe.h"

#include <gtest/gtest.h>

#include "tests/support/temp_dir.h"

namespace skinmap::server {
namespace {

Eigen::Vector3d voxel_world(const Volume8& v, int i, int j, int k) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> d(v.direction.data());
  return Eigen::Vector3d(v.offset.data()) + d * Eigen::Vector3d(i * v.spacing[0], j * v.spacing[1], k * v.spacing[2]);
}

TEST(VolumeReframe, EveryVoxelLandsWhereTheTransformSendsItThroughTheWrittenHeader) {
  Volume8 v;
  v.dims = {5, 4, 3};
  v.spacing = {0.2, 0.3, 0.5};
  v.offset = {-1.0, 2.0, 7.5};
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v.direction.data()) = tilt;
  v.voxels.resize(5 * 4 * 3);
  for (std::size_t n = 0; n < v.voxels.size(); ++n) v.voxels[n] = static_cast<std::uint8_t>(n * 7);
  const Rigid3 t = Rigid3::from_rotation_matrix(
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.2, -1, 0.4).normalized()).toRotationMatrix(), {12.0, -3.5, 40.0});

  // Through the file, as a client reads it.
  testing::TempDir dir;
  write_volume_mha(dir / "v.mha", volume_in_frame(v, t), true);
  const Volume8 moved = read_volume_mha(dir / "v.mha");
  EXPECT_EQ(moved.voxels, v.voxels);
  EXPECT_EQ(moved.dims, v.dims);
  double worst = 0.0;
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 4; ++j) {
      for (int i = 0; i < 5; ++i) worst = std::max(worst, (voxel_world(moved, i, j, k) - t * voxel_world(v, i, j, k)).norm());
    }
  }
  EXPECT_LT(worst, 1e-6);
}

}  // namespace
}  // namespace skinmap::server

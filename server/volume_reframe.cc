#include "server/volume_reframe.h"

namespace skinmap::server {

Volume8 volume_in_frame(Volume8 volume, const Rigid3& target_from_source) {
  const Eigen::Map<const Eigen::Vector3d> offset(volume.offset.data());
  const Eigen::Vector3d moved = target_from_source * Eigen::Vector3d(offset);
  using RowMajor3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
  const RowMajor3 direction = target_from_source.rotation_matrix() * Eigen::Map<const RowMajor3>(volume.direction.data());
  Eigen::Map<Eigen::Vector3d>(volume.offset.data()) = moved;
  Eigen::Map<RowMajor3>(volume.direction.data()) = direction;
  return volume;
}

}  // namespace skinmap::server

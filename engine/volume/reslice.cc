#include "engine/volume/reslice.h"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "engine/core/error.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

ReslicePlane plane_from_normal(const Eigen::Vector3d& center, const Eigen::Vector3d& normal,
                               const Eigen::Vector3d& in_plane_x, double pixel_mm, int width, int height) {
  if (!(normal.norm() > 1e-12))
    throw Error(ErrorKind::kInvalidArgument, "define reslice plane", "normal", "must not be zero");
  if (!(pixel_mm > 0) || width < 1 || height < 1)
    throw Error(ErrorKind::kInvalidArgument, "define reslice plane", "size", "need pixel_mm > 0 and a non-empty image");
  const Eigen::Vector3d n = normal.normalized();
  Eigen::Vector3d x = in_plane_x - in_plane_x.dot(n) * n;
  if (!(x.norm() > 1e-9))
    throw Error(ErrorKind::kInvalidArgument, "define reslice plane", "in-plane direction",
                "must not be parallel to the normal");
  x.normalize();
  const Eigen::Vector3d y = n.cross(x);
  ReslicePlane p;
  p.step_x = x * pixel_mm;
  p.step_y = y * pixel_mm;
  p.width = width;
  p.height = height;
  p.origin = center - p.step_x * (0.5 * (width - 1)) - p.step_y * (0.5 * (height - 1));
  return p;
}

ReslicePlane plane_from_frame(const Eigen::Matrix4d& m, int width, int height) {
  ReslicePlane p;
  p.origin = m.block<3, 1>(0, 3);
  p.step_x = m.block<3, 1>(0, 0);
  p.step_y = m.block<3, 1>(0, 1);
  p.width = width;
  p.height = height;
  return p;
}

ResliceOutput reslice(const Volume8& volume, const ReslicePlane& plane, const std::vector<std::uint8_t>* hit) {
  const VolumeGrid g = grid_of(volume);
  if (volume.voxels.size() != static_cast<std::size_t>(g.voxel_count()))
    throw Error(ErrorKind::kInvalidArgument, "reslice", "volume", "voxel count does not match dims");
  if (hit != nullptr && hit->size() != volume.voxels.size())
    throw Error(ErrorKind::kInvalidArgument, "reslice", "hit mask", "must have one entry per voxel");
  const Eigen::Matrix4d vox = g.voxel_from_world();
  const Eigen::Vector3d o = (vox * plane.origin.homogeneous()).head<3>();
  const Eigen::Vector3d sx = vox.topLeftCorner<3, 3>() * plane.step_x;
  const Eigen::Vector3d sy = vox.topLeftCorner<3, 3>() * plane.step_y;
  ResliceOutput out;
  out.samples = cv::Mat::zeros(plane.height, plane.width, CV_32FC1);
  out.image = cv::Mat::zeros(plane.height, plane.width, CV_8UC1);
  out.valid = cv::Mat::zeros(plane.height, plane.width, CV_8UC1);
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const std::uint8_t* data = volume.voxels.data();
  for (int r = 0; r < plane.height; ++r) {
    auto* sample = out.samples.ptr<float>(r);
    auto* img = out.image.ptr<std::uint8_t>(r);
    auto* ok = out.valid.ptr<std::uint8_t>(r);
    for (int c = 0; c < plane.width; ++c) {
      const Eigen::Vector3d p = o + c * sx + r * sy;
      const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
      // Samples exactly on the last voxel plane are inside: clamp their upper corner.
      if (fx < 0 || fy < 0 || fz < 0 || fx > nx - 1 || fy > ny - 1 || fz > nz - 1) continue;
      const int i = static_cast<int>(fx), j = static_cast<int>(fy), k = static_cast<int>(fz);
      const double tx = p.x() - fx, ty = p.y() - fy, tz = p.z() - fz;
      const int i1 = std::min(i + 1, nx - 1), j1 = std::min(j + 1, ny - 1), k1 = std::min(k + 1, nz - 1);
      const std::int64_t idx[8] = {g.index(i, j, k),  g.index(i1, j, k),  g.index(i, j1, k),  g.index(i1, j1, k),
                                   g.index(i, j, k1), g.index(i1, j, k1), g.index(i, j1, k1), g.index(i1, j1, k1)};
      const double w[8] = {(1 - tx) * (1 - ty) * (1 - tz), tx * (1 - ty) * (1 - tz), (1 - tx) * ty * (1 - tz),
                           tx * ty * (1 - tz),             (1 - tx) * (1 - ty) * tz, tx * (1 - ty) * tz,
                           (1 - tx) * ty * tz,             tx * ty * tz};
      double v = 0.0;
      bool all_hit = true;
      for (int q = 0; q < 8; ++q) {
        v += w[q] * data[idx[q]];
        if (hit != nullptr && w[q] > 0 && !(*hit)[static_cast<std::size_t>(idx[q])]) all_hit = false;
      }
      sample[c] = static_cast<float>(v);
      img[c] = static_cast<std::uint8_t>(std::min(255.0, v + 0.5));
      ok[c] = all_hit ? 255 : 0;
    }
  }
  return out;
}

}  // namespace skinmap

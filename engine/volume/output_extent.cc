#include "engine/volume/output_extent.h"

#include <cmath>
#include <string>

#include "engine/core/error.h"
#include "engine/volume/clip_mask.h"

namespace skinmap {

VolumeGrid output_extent_from_frames(const std::vector<Eigen::Matrix4d>& reference_from_pixel, int width,
                                     int height, const ClipRectangle& clip, double spacing_mm,
                                     std::int64_t max_voxels) {
  if (reference_from_pixel.empty())
    throw Error(ErrorKind::kInvalidArgument, "compute the output grid", "frames", "there are no frames");
  if (!(spacing_mm > 0.0) || !std::isfinite(spacing_mm))
    throw Error(ErrorKind::kInvalidArgument, "compute the output grid", "spacing", "must be a positive number");
  int ext[4];
  clip_extent(clip, width, height, ext);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  const double corners[4][2] = {{double(ext[0]), double(ext[2])},
                                {double(ext[0]), double(ext[3])},
                                {double(ext[1]), double(ext[2])},
                                {double(ext[1]), double(ext[3])}};
  for (std::size_t f = 0; f < reference_from_pixel.size(); ++f) {
    const Eigen::Matrix4d& m = reference_from_pixel[f];
    if (!m.allFinite())
      throw Error(ErrorKind::kInvalidArgument, "compute the output grid", "frame " + std::to_string(f),
                  "its pose is not finite");
    for (const auto& c : corners) {
      const Eigen::Vector3d p = (m * Eigen::Vector4d(c[0], c[1], 0.0, 1.0)).head<3>();
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  VolumeGrid grid;
  grid.origin = lo;
  grid.spacing = Eigen::Vector3d::Constant(spacing_mm);
  double voxels = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double n = std::round((hi[a] - lo[a]) / spacing_mm) + 1.0;
    voxels *= n;
    if (n > 1e6 || voxels > static_cast<double>(max_voxels))
      throw Error(ErrorKind::kLimitExceeded, "compute the output grid", "spacing",
                  "the frames span " + std::to_string(hi[a] - lo[a]) + " mm along axis " + std::to_string(a) +
                      ", too many voxels at " + std::to_string(spacing_mm) + " mm");
    grid.dims[a] = static_cast<int>(n);
  }
  return grid;
}

double mean_pixel_size(const Eigen::Matrix4d& reference_from_pixel) {
  return 0.5 * (reference_from_pixel.block<3, 1>(0, 0).norm() + reference_from_pixel.block<3, 1>(0, 1).norm());
}

}  // namespace skinmap

// Reslicing a volume back to 2-D: a plane through the volume sampled with trilinear
// interpolation, for checking a reconstruction against the frames it came from.
// Thread-safe (pure functions).
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>

#include "engine/io/metaimage.h"

namespace skinmap {

struct ReslicePlane {
  // World position of output pixel (0, 0) and the world displacement of one output
  // column (x) and one output row (y), in mm.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d step_x = Eigen::Vector3d::UnitX();
  Eigen::Vector3d step_y = Eigen::Vector3d::UnitY();
  int width = 0;
  int height = 0;
};

// A plane centred on `center` with normal `normal` and columns along `in_plane_x`
// (projected onto the plane), `pixel_mm` apart. Throws Error(kInvalidArgument) for a
// zero normal or an in-plane direction parallel to it.
ReslicePlane plane_from_normal(const Eigen::Vector3d& center, const Eigen::Vector3d& normal,
                               const Eigen::Vector3d& in_plane_x, double pixel_mm, int width, int height);
// The plane of an input frame: reference_from_pixel maps (column, row, 0, 1) to world.
ReslicePlane plane_from_frame(const Eigen::Matrix4d& reference_from_pixel, int width, int height);

struct ResliceOutput {
  cv::Mat samples;  // CV_32FC1, width x height: the interpolated value, 0 outside the volume
  cv::Mat image;    // CV_8UC1: samples rounded
  cv::Mat valid;  // CV_8UC1, 255 where all 8 neighbour voxels exist (and, with `hit`, were hit)
};

// `hit` (optional, same size as volume.voxels): voxels that hold data; samples touching
// a voxel without data are marked invalid so validations compare only real data.
ResliceOutput reslice(const Volume8& volume, const ReslicePlane& plane, const std::vector<std::uint8_t>* hit = nullptr);

}  // namespace skinmap

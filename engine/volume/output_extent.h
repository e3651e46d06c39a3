// The automatic output grid: the bounding box of every frame's clip rectangle in the
// reference frame, with IGSIO's rule (vtkIGSIOVolumeReconstructor::
// SetOutputExtentFromFrameList) so PLUS configs give PLUS's grid: the four corners of
// the inclusive clip extent of each frame, origin at the box's minimum corner, and
// round(size / spacing) + 1 voxels per axis. Axis-aligned in the reference frame.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "engine/volume/reconstruction_options.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

// reference_from_pixel: per frame, maps (column, row, 0, 1) to reference mm.
// Throws Error(kInvalidArgument) for no frames, a bad spacing, non-finite poses, or a
// grid above `max_voxels`.
VolumeGrid output_extent_from_frames(const std::vector<Eigen::Matrix4d>& reference_from_pixel, int width,
                                     int height, const ClipRectangle& clip, double spacing_mm,
                                     std::int64_t max_voxels = std::int64_t{1} << 32);

// Mean pixel size (mm) of a frame: the lengths of the pixel axes of reference_from_pixel.
double mean_pixel_size(const Eigen::Matrix4d& reference_from_pixel);

}  // namespace skinmap

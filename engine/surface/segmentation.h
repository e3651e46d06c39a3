// Segmenting a structure in a compounded volume: an optional Gaussian smoothing, then a
// grey threshold, either everywhere or only for the 6-connected region around a seed
// point (region growing), so one bone or vessel is measured and not every bright voxel.
//
// The result keeps the smoothed grey field next to the mask, because a surface
// contoured from grey values at the threshold is placed to a fraction of a voxel, while
// one contoured from the binary mask is a staircase (its area is ~1.5x too large).
// No VTK here. Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/io/metaimage.h"
#include "engine/volume/volume_grid.h"

namespace skinmap {

struct SegmentationOptions {
  double threshold = 128.0;                // inside: smoothed grey >= threshold
  std::optional<Eigen::Vector3d> seed_mm;  // world point (mm); empty: threshold only
  double smoothing_sigma_mm = 0.0;         // Gaussian sigma before thresholding; 0: none
};

struct Segmentation {
  VolumeGrid grid;
  // Smoothed grey values, with every voxel outside the segmented region held just below
  // the threshold, so contouring `field` at `iso` outlines exactly the region.
  std::vector<float> field;
  std::vector<std::uint8_t> mask;  // 1 inside the region
  float iso = 128.0f;
  std::int64_t inside_voxels = 0;
  // inside_voxels times the voxel volume, in ml: the staircase volume, a cross-check of
  // the surface's volume.
  double voxel_volume_ml() const;
};

// Throws Error(kInvalidArgument) for an empty volume, a negative sigma, or a seed
// outside the grid or below the threshold (naming the seed's grey value).
Segmentation segment(const Volume8& volume, const SegmentationOptions& options);

}  // namespace skinmap

// The ultrasound image regularity of thesis 2.3: the central region of the current frame
// projected into the previous frame's plane, compared pixel by pixel with the previous
// frame's intensity there (interpolated), 255 where the projection falls outside it.
// Both frames are low-passed first so the comparison varies smoothly with the pose.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "engine/fusion/fusion_options.h"
#include "engine/fusion/ultrasound_frames.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct RegularityImage {
  int width = 0;
  int height = 0;
  std::vector<double> grey;  // low-passed intensities, row-major
};

// `grey8` is an 8-bit single-channel frame; throws Error(kInvalidArgument) otherwise.
RegularityImage smooth_ultrasound(const cv::Mat& grey8, double blur_sigma_px);

// A pixel of the current frame's central region: its position in the image frame (mm)
// and its low-passed intensity.
struct RegularitySample {
  Eigen::Vector3d image_mm = Eigen::Vector3d::Zero();
  double grey = 0.0;
};

std::vector<RegularitySample> central_samples(const RegularityImage& image, const UltrasoundGeometry& geometry,
                                              const FusionOptions& options);

// Samples per row of central_samples' grid (they come row by row).
int central_columns(const RegularityImage& image, const FusionOptions& options);

struct RegularityScore {
  double mean_abs_grey = 0.0;  // over all samples, outside ones counted as `outside_grey`
  int samples = 0;
  int outside = 0;
};

// `previous_from_current` maps the current image frame into the previous one.
RegularityScore regularity(const RegularityImage& previous, const std::vector<RegularitySample>& current,
                           const Rigid3& previous_from_current, const UltrasoundGeometry& geometry,
                           double outside_grey);

// Per sample, its grey minus the previous frame's there; NaN where it falls outside.
std::vector<double> regularity_differences(const RegularityImage& previous, const std::vector<RegularitySample>& current,
                                           const Rigid3& previous_from_current, const UltrasoundGeometry& geometry);

}  // namespace skinmap

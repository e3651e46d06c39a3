#include "engine/fusion/regularity_image.h"

#include <cmath>
#include <limits>

#include <ceres/cubic_interpolation.h>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap {

RegularityImage smooth_ultrasound(const cv::Mat& grey8, double blur_sigma_px) {
  if (grey8.empty() || grey8.type() != CV_8UC1) {
    throw Error(ErrorKind::kInvalidArgument, "smooth ultrasound frame", "frame", "must be a non-empty 8-bit grey image");
  }
  cv::Mat as_double, blurred;
  grey8.convertTo(as_double, CV_64F);
  cv::GaussianBlur(as_double, blurred, cv::Size(), blur_sigma_px, blur_sigma_px, cv::BORDER_REPLICATE);
  RegularityImage image;
  image.width = blurred.cols;
  image.height = blurred.rows;
  image.grey.assign(blurred.begin<double>(), blurred.end<double>());
  return image;
}

namespace {

struct Roi {
  int c0, c1, r0, r1;
};

Roi central_roi(const RegularityImage& image, const FusionOptions& options) {
  return {static_cast<int>(std::ceil(options.roi_sides * image.width)),
          static_cast<int>(std::floor((1.0 - options.roi_sides) * image.width)),
          static_cast<int>(std::ceil(options.roi_top * image.height)),
          static_cast<int>(std::floor((1.0 - options.roi_bottom) * image.height))};
}

}  // namespace

int central_columns(const RegularityImage& image, const FusionOptions& options) {
  const Roi roi = central_roi(image, options);
  return roi.c1 > roi.c0 ? (roi.c1 - roi.c0 + options.stride_px - 1) / options.stride_px : 0;
}

std::vector<RegularitySample> central_samples(const RegularityImage& image, const UltrasoundGeometry& geometry,
                                              const FusionOptions& options) {
  const auto [c0, c1, r0, r1] = central_roi(image, options);
  std::vector<RegularitySample> samples;
  for (int r = r0; r < r1; r += options.stride_px) {
    for (int c = c0; c < c1; c += options.stride_px) {
      RegularitySample s;
      s.image_mm = Eigen::Vector3d(c * geometry.spacing_x_mm, r * geometry.spacing_y_mm, 0.0);
      s.grey = image.grey[static_cast<std::size_t>(r) * static_cast<std::size_t>(image.width) + static_cast<std::size_t>(c)];
      samples.push_back(s);
    }
  }
  return samples;
}

RegularityScore regularity(const RegularityImage& previous, const std::vector<RegularitySample>& current,
                           const Rigid3& previous_from_current, const UltrasoundGeometry& geometry,
                           double outside_grey) {
  const ceres::Grid2D<double> grid(previous.grey.data(), 0, previous.height, 0, previous.width);
  const ceres::BiCubicInterpolator<ceres::Grid2D<double>> interpolator(grid);
  RegularityScore score;
  double sum = 0.0;
  for (const RegularitySample& s : current) {
    const Eigen::Vector3d p = previous_from_current * s.image_mm;
    const double c = p.x() / geometry.spacing_x_mm, r = p.y() / geometry.spacing_y_mm;
    ++score.samples;
    if (!(c >= 0.0 && c <= previous.width - 1 && r >= 0.0 && r <= previous.height - 1)) {
      ++score.outside;
      sum += outside_grey;
      continue;
    }
    double value = 0.0;
    interpolator.Evaluate(r, c, &value);
    sum += std::abs(s.grey - value);
  }
  score.mean_abs_grey = score.samples > 0 ? sum / score.samples : 0.0;
  return score;
}

std::vector<double> regularity_differences(const RegularityImage& previous, const std::vector<RegularitySample>& current,
                                           const Rigid3& previous_from_current, const UltrasoundGeometry& geometry) {
  const ceres::Grid2D<double> grid(previous.grey.data(), 0, previous.height, 0, previous.width);
  const ceres::BiCubicInterpolator<ceres::Grid2D<double>> interpolator(grid);
  std::vector<double> out;
  out.reserve(current.size());
  for (const RegularitySample& s : current) {
    const Eigen::Vector3d p = previous_from_current * s.image_mm;
    const double c = p.x() / geometry.spacing_x_mm, r = p.y() / geometry.spacing_y_mm;
    if (!(c >= 0.0 && c <= previous.width - 1 && r >= 0.0 && r <= previous.height - 1)) {
      out.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    double value = 0.0;
    interpolator.Evaluate(r, c, &value);
    out.push_back(s.grey - value);
  }
  return out;
}

}  // namespace skinmap

#include "engine/fusion/pose_fusion.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Cholesky>

#include "engine/core/error.h"
#include "engine/estimators/absolute_pose.h"
#include "engine/estimators/dense_jacobian.h"
#include "engine/fusion/fusion_costs.h"
#include "engine/fusion/probe_motion.h"
#include "engine/fusion/regularity_image.h"
#include "engine/fusion/sample_correlation.h"
#include "engine/slam/reprojection_cost.h"

namespace skinmap {

namespace {

using Clock = std::chrono::steady_clock;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// Used when a session is too short to measure a spread: the thesis' lower-leg scans
// move ~0.26 mm per frame with hand tremor of tens of micrometres.
constexpr double kFallbackPriorMm = 0.05;
constexpr double kFallbackPriorDeg = 0.1;
constexpr double kFallbackUltrasoundGrey = 8.0;
// As measured on simulated sweeps with the default blur and stride (3.7, fusion tests).
constexpr double kFallbackSamplesPerIndependent = 4.0;
constexpr int kUltrasoundPairsMeasured = 40;

double rms_px(const Rigid3& camera_from_world, const SkinMap& map, const SlamFrame& frame, const Eigen::Matrix3d& K) {
  double sq = 0.0;
  for (std::size_t j = 0; j < frame.map_points.size(); ++j) {
    sq += squared_reprojection_error(camera_from_world, K, map.point(frame.map_points[j]).position, frame.pixels[j]);
  }
  return frame.map_points.empty() ? 0.0 : std::sqrt(sq / static_cast<double>(frame.map_points.size()));
}

Rigid3 image_from_world(const Rigid3& camera_from_world, const Rigid3& camera_from_image) {
  return camera_from_image.inverse() * camera_from_world;
}

struct UltrasoundNoise {
  double scale = 0.0;                    // Laplace b, grey levels
  double samples_per_independent = 1.0;  // sample_correlation.h
};

// At the camera-only poses, over evenly spaced pairs of consecutive tracked frames: the
// Laplace scale b of |I_i - I_{i-1}| (its maximum likelihood estimate is the mean
// absolute difference) and the differences' correlation between neighbouring samples,
// each the median over the pairs.
std::optional<UltrasoundNoise> measure_ultrasound_noise(const SlamResult& slam, UltrasoundFrameSource& ultrasound,
                                                        const UltrasoundGeometry& geometry, const FusionOptions& options) {
  std::vector<std::size_t> pairs;
  for (std::size_t i = 1; i < slam.frames.size(); ++i) {
    if (slam.frames[i].tracked && slam.frames[i - 1].tracked) pairs.push_back(i);
  }
  if (pairs.empty()) return std::nullopt;
  const std::size_t step = std::max<std::size_t>(1, pairs.size() / kUltrasoundPairsMeasured);
  std::vector<double> scores, factors;
  for (std::size_t k = 0; k < pairs.size(); k += step) {
    const std::size_t i = pairs[k];
    const RegularityImage previous = smooth_ultrasound(ultrasound.ultrasound_frame(i - 1), options.blur_sigma_px);
    const RegularityImage current = smooth_ultrasound(ultrasound.ultrasound_frame(i), options.blur_sigma_px);
    const Rigid3 previous_from_current = image_from_world(slam.frames[i - 1].camera_from_world, geometry.camera_from_image) *
                                         image_from_world(slam.frames[i].camera_from_world, geometry.camera_from_image).inverse();
    const std::vector<RegularitySample> samples = central_samples(current, geometry, options);
    scores.push_back(regularity(previous, samples, previous_from_current, geometry, options.outside_grey).mean_abs_grey);
    const int columns = central_columns(current, options);
    if (columns > 0) {
      const SampleCorrelation c =
          sample_correlation(regularity_differences(previous, samples, previous_from_current, geometry), columns);
      if (c.pairs > 0) factors.push_back(c.samples_per_independent);
    }
  }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  UltrasoundNoise noise;
  noise.scale = median(scores);
  noise.samples_per_independent = factors.empty() ? 1.0 : median(factors);
  return noise;
}

std::array<double, 6> difference(const std::array<double, 6>& a, const std::array<double, 6>& b) {
  std::array<double, 6> d{};
  for (std::size_t k = 0; k < 6; ++k) d[k] = a[k] - b[k];
  return d;
}

// J^T J of some residual blocks at the solution, robust losses applied (the
// Gauss-Newton information ceres::Covariance would use).
Matrix6 information(ceres::Problem& problem, const std::vector<ceres::ResidualBlockId>& blocks) {
  if (blocks.empty()) return Matrix6::Zero();
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.residual_blocks = blocks;
  const Eigen::MatrixXd J = dense_jacobian(problem, evaluate);
  return J.cols() == 6 ? Matrix6(J.transpose() * J) : Matrix6::Zero();
}

// Covariance of the fused pose x = argmin camera(x) + relative(x - x_prev) with x_prev
// itself uncertain (C_prev): H^-1 (H + I_rel C_prev I_rel) H^-1, H = I_cam + I_rel. For
// close poses a common change of both parameter vectors leaves the relative terms
// unchanged, so x_prev's error enters as theirs. Without C_prev, H^-1.
std::optional<Matrix6> fused_covariance(const Matrix6& camera, const Matrix6& relative,
                                        const std::optional<Matrix6>& previous) {
  const Matrix6 H = camera + relative;
  const Eigen::LDLT<Matrix6> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || H.diagonal().minCoeff() <= 0.0) return std::nullopt;
  const Matrix6 H_inverse = ldlt.solve(Matrix6::Identity());
  Matrix6 C = previous ? Matrix6(H_inverse * (H + relative * *previous * relative) * H_inverse) : H_inverse;
  C = 0.5 * (C + C.transpose());
  if (!C.allFinite()) return std::nullopt;
  return C;
}

struct FrameSolve {
  std::array<double, 6> camera{};
  bool usable = false;
  std::optional<Matrix6> covariance;
};

struct FramePriors {
  const RegularityImage* previous_image = nullptr;
  Rigid3 previous_camera_from_world;
  std::optional<Matrix6> previous_covariance;
  std::optional<ProbeStep> predicted;
  double reprojection_sigma_px = 1.0;
};

FrameSolve solve_frame(const SlamResult& slam, const SlamFrame& frame, const RegularityImage& current,
                       const FramePriors& priors, const FusionResult& spreads, const UltrasoundGeometry& geometry,
                       const Eigen::Matrix3d& K, const FusionOptions& options) {
  FrameSolve solve;
  solve.camera = slam_detail::camera_parameters(frame.camera_from_world);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);

  // The camera's terms fix the pose absolutely; the prior's and the image's only
  // relative to the previous pose (whose own error they carry over).
  std::vector<ceres::ResidualBlockId> camera_blocks, prior_blocks, image_blocks;
  const double inverse_px = 1.0 / priors.reprojection_sigma_px;
  ceres::HuberLoss huber(options.huber_px * inverse_px);
  for (std::size_t j = 0; j < frame.map_points.size(); ++j) {
    auto* cost = new fusion_detail::FixedPointReprojectionCost{slam.map.point(frame.map_points[j]).position,
                                                                 frame.pixels[j], K, inverse_px};
    camera_blocks.push_back(problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<fusion_detail::FixedPointReprojectionCost, 2, 6>(cost), &huber, solve.camera.data()));
  }

  const Rigid3 previous_from_world = image_from_world(priors.previous_camera_from_world, geometry.camera_from_image);
  if (priors.predicted) {
    auto* cost = new fusion_detail::MotionPriorCost{previous_from_world,
                                                      geometry.camera_from_image,
                                                      priors.predicted->translation,
                                                      priors.predicted->rotation,
                                                      1.0 / spreads.prior_translation_mm,
                                                      1.0 / (spreads.prior_rotation_deg * M_PI / 180.0)};
    prior_blocks.push_back(problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<fusion_detail::MotionPriorCost, 6, 6>(cost), nullptr, solve.camera.data()));
  }

  // |d| / b smoothed below `delta`: residual d / sqrt(delta b) under soft-L1 with scale
  // sqrt(delta / b) costs d^2 / (2 delta b) near 0 and |d| / b beyond delta.
  const double b = spreads.ultrasound_grey, delta = options.ultrasound_smooth_grey;
  ceres::SoftLOneLoss laplace(std::sqrt(delta / b));
  // Each sample weighs 1 / samples_per_independent: correlated neighbours share one
  // sample's information.
  ceres::ScaledLoss weighted_laplace(&laplace, 1.0 / spreads.ultrasound_samples_per_independent, ceres::DO_NOT_TAKE_OWNERSHIP);
  const ceres::Grid2D<double> grid(priors.previous_image->grey.data(), 0, priors.previous_image->height, 0,
                                   priors.previous_image->width);
  const fusion_detail::Interpolator interpolator(grid);
  const Eigen::Matrix3d previous_R = previous_from_world.rotation_matrix();
  for (const RegularitySample& s : central_samples(current, geometry, options)) {
    auto* cost = new fusion_detail::UltrasoundRegularityCost{geometry.camera_from_image * s.image_mm,
                                                               s.grey,
                                                               previous_R,
                                                               previous_from_world.translation,
                                                               &interpolator,
                                                               geometry.spacing_x_mm,
                                                               geometry.spacing_y_mm,
                                                               priors.previous_image->width,
                                                               priors.previous_image->height,
                                                               options.outside_grey,
                                                               1.0 / std::sqrt(delta * b)};
    image_blocks.push_back(problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<fusion_detail::UltrasoundRegularityCost, 1, 6>(cost), &weighted_laplace,
        solve.camera.data()));
  }

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver.minimizer_type = ceres::TRUST_REGION;
  solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver.max_num_iterations = options.max_iterations;
  solver.logging_type = ceres::SILENT;
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  solve.usable = summary.IsSolutionUsable() &&
                 std::all_of(solve.camera.begin(), solve.camera.end(), [](double v) { return std::isfinite(v); });
  if (solve.usable && options.covariance) {
    std::vector<ceres::ResidualBlockId> relative_blocks = prior_blocks;
    relative_blocks.insert(relative_blocks.end(), image_blocks.begin(), image_blocks.end());
    solve.covariance = fused_covariance(information(problem, camera_blocks), information(problem, relative_blocks),
                                        priors.previous_covariance);
  }
  return solve;
}

// sqrt(d^T S^-1 d) of the parameter change under the camera-only covariance S; infinite
// when S is missing or not positive definite (nothing then licenses a move).
double sigma_moved(const std::array<double, 6>& fused, const std::array<double, 6>& camera,
                   const std::optional<Matrix6>& covariance) {
  if (!covariance) return std::numeric_limits<double>::infinity();
  const std::array<double, 6> d = difference(fused, camera);
  const Eigen::Map<const Eigen::Matrix<double, 6, 1>> v(d.data());
  const Eigen::LDLT<Matrix6> ldlt(*covariance);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return std::numeric_limits<double>::infinity();
  const double m2 = v.dot(ldlt.solve(v));
  return m2 >= 0.0 ? std::sqrt(m2) : std::numeric_limits<double>::infinity();
}

}  // namespace

const char* to_string(FusionOutcome outcome) {
  switch (outcome) {
    case FusionOutcome::kUntracked: return "untracked";
    case FusionOutcome::kFused: return "fused";
    case FusionOutcome::kNoPrevious: return "camera only: previous frame untracked";
    case FusionOutcome::kGuardReprojection: return "camera only: fused pose raised the reprojection error";
    case FusionOutcome::kGuardCovariance: return "camera only: fused pose outside the camera covariance";
    case FusionOutcome::kSolverFailed: return "camera only: no usable solution";
  }
  return "unknown";
}

FusionResult fuse_poses(const SlamResult& slam, const std::vector<double>& times, UltrasoundFrameSource& ultrasound,
                        const UltrasoundGeometry& geometry, const Eigen::Matrix3d& K, const FusionOptions& options,
                        Progress& progress) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "pose fusion", "FusionOptions", bad);
  }
  const std::size_t n = slam.frames.size();
  if (times.size() != n || ultrasound.size() != n) {
    throw Error(ErrorKind::kInvalidArgument, "pose fusion", "frames",
                "SLAM has " + std::to_string(n) + " frames but there are " + std::to_string(times.size()) +
                    " frame times and " + std::to_string(ultrasound.size()) + " ultrasound frames");
  }
  if (!(geometry.spacing_x_mm > 0.0 && geometry.spacing_y_mm > 0.0)) {
    throw Error(ErrorKind::kInvalidArgument, "pose fusion", "ultrasound spacing", "must be positive");
  }
  const auto start = Clock::now();
  FusionResult result;
  result.frames.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const SlamFrame& f = slam.frames[i];
    FusedFrame& out = result.frames[i];
    out.outcome = f.tracked ? FusionOutcome::kNoPrevious : FusionOutcome::kUntracked;
    out.camera_from_world = f.camera_from_world;
    out.covariance = f.covariance;
    out.camera_rms_px = out.fused_rms_px = f.rms_px;
  }
  if (!slam.metric) {
    result.skipped = "arbitrary scale: the ultrasound geometry is in mm, the poses are not";
    return result;
  }

  std::vector<std::optional<Rigid3>> camera_only(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (slam.frames[i].tracked) camera_only[i] = slam.frames[i].camera_from_world;
  }
  const PriorSpread measured = measure_prior_spread(camera_only, times, geometry.camera_from_image);
  result.measured_prior = options.prior_translation_mm <= 0.0 || options.prior_rotation_deg <= 0.0;
  const bool enough = measured.samples >= 5 && measured.translation_mm > 0.0 && measured.rotation_deg > 0.0;
  result.prior_translation_mm = options.prior_translation_mm > 0.0 ? options.prior_translation_mm
                                : enough                          ? measured.translation_mm
                                                                  : kFallbackPriorMm;
  result.prior_rotation_deg = options.prior_rotation_deg > 0.0 ? options.prior_rotation_deg
                              : enough                        ? measured.rotation_deg
                                                              : kFallbackPriorDeg;
  result.measured_ultrasound = options.ultrasound_grey <= 0.0;
  result.measured_correlation = options.ultrasound_samples_per_independent <= 0.0;
  const std::optional<UltrasoundNoise> noise = result.measured_ultrasound || result.measured_correlation
                                                   ? measure_ultrasound_noise(slam, ultrasound, geometry, options)
                                                   : std::nullopt;
  if (options.ultrasound_grey > 0.0) {
    result.ultrasound_grey = options.ultrasound_grey;
  } else {
    result.ultrasound_grey = noise && noise->scale >= 0.5 ? noise->scale : kFallbackUltrasoundGrey;
  }
  if (options.ultrasound_samples_per_independent > 0.0) {
    result.ultrasound_samples_per_independent = options.ultrasound_samples_per_independent;
  } else {
    result.ultrasound_samples_per_independent = noise ? noise->samples_per_independent : kFallbackSamplesPerIndependent;
  }

  progress.begin("fusion", static_cast<std::int64_t>(n));
  std::optional<RegularityImage> previous_image;
  for (std::size_t i = 0; i < n; ++i) {
    progress.check_cancelled();
    progress.advance();
    const SlamFrame& frame = slam.frames[i];
    if (!frame.tracked) {
      previous_image.reset();
      continue;
    }
    RegularityImage current = smooth_ultrasound(ultrasound.ultrasound_frame(i), options.blur_sigma_px);
    FusedFrame& out = result.frames[i];
    if (!previous_image || i == 0 || !slam.frames[i - 1].tracked) {
      previous_image = std::move(current);
      continue;
    }
    const auto frame_start = Clock::now();
    FramePriors priors;
    priors.previous_image = &*previous_image;
    priors.previous_camera_from_world = result.frames[i - 1].camera_from_world;
    priors.previous_covariance = result.frames[i - 1].covariance;
    priors.reprojection_sigma_px =
        options.reprojection_px > 0.0 ? options.reprojection_px : std::max(frame.rms_px, options.min_reprojection_px);
    if (i >= 2 && slam.frames[i - 2].tracked) {
      const ProbeStep last = probe_step(result.frames[i - 2].camera_from_world, result.frames[i - 1].camera_from_world,
                                        geometry.camera_from_image);
      priors.predicted = predicted_step(last, times[i - 1] - times[i - 2], times[i] - times[i - 1]);
    }
    const Rigid3 previous_from_world = image_from_world(priors.previous_camera_from_world, geometry.camera_from_image);
    const std::vector<RegularitySample> samples = central_samples(current, geometry, options);
    out.camera_us_grey = regularity(*previous_image, samples,
                                    previous_from_world * image_from_world(frame.camera_from_world, geometry.camera_from_image).inverse(),
                                    geometry, options.outside_grey).mean_abs_grey;
    const FrameSolve solve = solve_frame(slam, frame, current, priors, result, geometry, K, options);
    const std::array<double, 6> camera = slam_detail::camera_parameters(frame.camera_from_world);
    if (!solve.usable) {
      out.outcome = FusionOutcome::kSolverFailed;
    } else {
      const Rigid3 fused = slam_detail::camera_from_parameters(solve.camera);
      out.fused_rms_px = rms_px(fused, slam.map, frame, K);
      out.camera_rms_px = rms_px(frame.camera_from_world, slam.map, frame, K);
      out.sigma_moved = sigma_moved(solve.camera, camera, frame.covariance);
      out.fused_us_grey = regularity(*previous_image, samples,
                                     previous_from_world * image_from_world(fused, geometry.camera_from_image).inverse(),
                                     geometry, options.outside_grey).mean_abs_grey;
      if (out.fused_rms_px > out.camera_rms_px * (1.0 + options.max_rms_increase)) {
        out.outcome = FusionOutcome::kGuardReprojection;
      } else if (!(out.sigma_moved <= options.max_sigma)) {
        out.outcome = FusionOutcome::kGuardCovariance;
      } else {
        out.outcome = FusionOutcome::kFused;
        out.camera_from_world = fused;
        if (solve.covariance) out.covariance = solve.covariance;
      }
    }
    if (out.outcome != FusionOutcome::kFused) {
      out.fused_rms_px = out.camera_rms_px;
      out.fused_us_grey = out.camera_us_grey;
    }
    out.seconds = seconds_since(frame_start);
    previous_image = std::move(current);
  }
  progress.end();
  for (const FusedFrame& f : result.frames) {
    result.fused += f.outcome == FusionOutcome::kFused ? 1 : 0;
    result.kept += f.outcome != FusionOutcome::kFused && f.outcome != FusionOutcome::kUntracked ? 1 : 0;
  }
  result.seconds = seconds_since(start);
  return result;
}

void apply_fused_poses(SlamResult& slam, const FusionResult& fusion) {
  check_internal(fusion.frames.size() == slam.frames.size(), "fusion frames match SLAM frames", "apply_fused_poses");
  for (std::size_t i = 0; i < slam.frames.size(); ++i) {
    if (!slam.frames[i].tracked) continue;
    slam.frames[i].camera_from_world = fusion.frames[i].camera_from_world;
    slam.frames[i].covariance = fusion.frames[i].covariance;
    slam.frames[i].rms_px = fusion.frames[i].fused_rms_px;
  }
}

}  // namespace skinmap

// The skin is a smooth surface: over a few millimetres it is nearly a plane in depth.
// A triangulated point off the plane of its neighbours in the image is not on the skin:
// gel drifting along with the probe triangulates like a layer 15-20% deeper (it moves
// across the image slower than the skin beneath it), and a false match anywhere along
// its epipolar segment lands at a wrong depth that reprojection checks cannot see.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace skinmap {

struct SurfaceConsistencyOptions {
  double radius_px = 60.0;          // neighbourhood in the image (~2.5 mm of skin)
  int min_neighbours = 5;           // fewer: no evidence, the point is kept
  double max_relative_depth = 0.05; // off the neighbours' plane by more: rejected

  std::string check() const;
};

// Points seen from one camera: their ideal pixels and depths (z in that camera).
struct DepthSamples {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
};

// For each candidate: whether its depth agrees with the plane fitted (with one pass of
// outlier trimming) to the depths of the references and the other candidates around
// it. Ghost layers fail this as long as they are a minority in each neighbourhood.
std::vector<bool> consistent_with_local_surface(const DepthSamples& references, const DepthSamples& candidates,
                                                const SurfaceConsistencyOptions& options);

}  // namespace skinmap

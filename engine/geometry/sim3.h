// Similarity transforms (uniform scale, rotation, translation): x_b = scale * R x_a + t.
//
// Naming follows Rigid3: `b_from_a` maps frame a into frame b. Used where scale is
// unknown, e.g. to align a monocular trajectory to ground truth in benchmarks.
// Invariant: scale > 0 and rigid.rotation is a unit quaternion.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/geometry/rigid3.h"

namespace skinmap {

struct Sim3 {
  double scale = 1.0;
  Rigid3 rigid;  // R and t of x_b = scale * R x_a + t (t is not scaled)

  static Sim3 identity() { return Sim3{}; }

  // Composition: (b_from_c * c_from_a) is b_from_a.
  Sim3 operator*(const Sim3& rhs) const;
  Sim3 inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return scale * (rigid.rotation * point) + rigid.translation;
  }

  Eigen::Matrix4d to_matrix4() const;
  std::array<double, 16> to_row_major16() const;

  // Throws Error(kInvalidArgument) naming why when `m` is not a similarity: last row
  // not 0 0 0 1, non-uniform scale (column norms differ by more than `tolerance`
  // relative), non-positive scale (a reflection or a collapse), or a rotation part that
  // is not orthonormal after dividing out the scale.
  static Sim3 from_matrix4(const Eigen::Matrix4d& m, double tolerance = 1e-6);
  static Sim3 from_row_major16(const std::array<double, 16>& values, double tolerance = 1e-6);
  static Sim3 from_row_major16(const std::vector<double>& values, double tolerance = 1e-6);
  static Sim3 from_row_major16(const double* values, std::size_t count, double tolerance = 1e-6);
};

// The least-squares transform target_from_source minimising
// sum |target_i - (s R source_i + t)|^2 (Umeyama 1991); s = 1 when !with_scale.
// Throws Error(kInvalidArgument) when the sizes differ, there are fewer than 3 pairs,
// a point is not finite, or either set is degenerate (all points coincide or lie on one
// line, so the rotation about that line is undetermined).
Sim3 align_umeyama(const std::vector<Eigen::Vector3d>& source,
                   const std::vector<Eigen::Vector3d>& target, bool with_scale);

}  // namespace skinmap

// The Jacobian of a Ceres problem (or some of its residual blocks) at the current
// parameters, robust losses applied, as a dense matrix: for the small problems whose
// J^T J we read (conditioning, Gauss-Newton information).
#pragma once

#include <cstddef>

#include <Eigen/Core>
#include <ceres/crs_matrix.h>
#include <ceres/problem.h>

namespace skinmap {

inline Eigen::MatrixXd dense_jacobian(ceres::Problem& problem,
                                      const ceres::Problem::EvaluateOptions& options = ceres::Problem::EvaluateOptions()) {
  ceres::CRSMatrix crs;
  problem.Evaluate(options, nullptr, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int k = crs.rows[static_cast<std::size_t>(r)]; k < crs.rows[static_cast<std::size_t>(r) + 1]; ++k) {
      J(r, crs.cols[static_cast<std::size_t>(k)]) = crs.values[static_cast<std::size_t>(k)];
    }
  }
  return J;
}

}  // namespace skinmap

#include "engine/geometry/trajectory_error.h"

#include <algorithm>
#include <cmath>

namespace skinmap {

std::optional<TrajectoryError> trajectory_error(const std::vector<std::optional<Rigid3>>& estimated,
                                                const std::vector<Rigid3>& truth, bool align_scale) {
  const std::size_t n = std::min(estimated.size(), truth.size());
  std::size_t reference = n;
  for (std::size_t i = 0; i < n && reference == n; ++i) {
    if (estimated[i]) reference = i;
  }
  if (reference == n) return std::nullopt;
  TrajectoryError result;
  result.reference = reference;
  const Rigid3 est_ref_inv = estimated[reference]->inverse();
  const Rigid3 true_ref_inv = truth[reference].inverse();
  std::vector<double> travel(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    travel[i] = travel[i - 1] + (truth[i].translation - truth[i - 1].translation).norm();
  }
  std::vector<Rigid3> est_rel, true_rel;
  std::vector<std::size_t> indices;
  for (std::size_t i = 0; i < n; ++i) {
    if (!estimated[i]) continue;
    est_rel.push_back(est_ref_inv * *estimated[i]);
    true_rel.push_back(true_ref_inv * truth[i]);
    indices.push_back(i);
  }
  if (align_scale) {
    double num = 0.0, den = 0.0;
    for (std::size_t j = 0; j < est_rel.size(); ++j) {
      num += est_rel[j].translation.dot(true_rel[j].translation);
      den += est_rel[j].translation.squaredNorm();
    }
    if (den > 0.0 && num > 0.0) result.scale = num / den;
    for (Rigid3& r : est_rel) r.translation *= result.scale;
  }
  double t_num = 0.0, r_num = 0.0, den = 0.0;
  for (std::size_t j = 0; j < est_rel.size(); ++j) {
    PoseError e;
    e.index = indices[j];
    e.travel_mm = std::abs(travel[indices[j]] - travel[reference]);
    e.translation_xyz_mm = est_rel[j].translation - true_rel[j].translation;
    e.translation_mm = e.translation_xyz_mm.norm();
    e.rotation_deg = rotation_distance_deg(est_rel[j], true_rel[j]);
    result.mean_translation_mm += e.translation_mm;
    result.mean_rotation_deg += e.rotation_deg;
    result.max_translation_mm = std::max(result.max_translation_mm, e.translation_mm);
    result.max_rotation_deg = std::max(result.max_rotation_deg, e.rotation_deg);
    t_num += e.translation_mm * e.travel_mm;
    r_num += e.rotation_deg * e.travel_mm;
    den += e.travel_mm * e.travel_mm;
    result.travel_mm = std::max(result.travel_mm, std::abs(e.travel_mm));
    result.frames.push_back(e);
  }
  const double count = static_cast<double>(result.frames.size());
  result.mean_translation_mm /= count;
  result.mean_rotation_deg /= count;
  if (den > 0.0) {
    result.drift_mm_per_10mm = 10.0 * t_num / den;
    result.drift_deg_per_10mm = 10.0 * r_num / den;
  }
  return result;
}

}  // namespace skinmap

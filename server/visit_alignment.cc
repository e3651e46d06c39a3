#include "server/visit_alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace skinmap::server {
namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

double centre_error(const Rigid3& candidate, const std::pair<Rigid3, Rigid3>& p) {
  return (p.first.translation - candidate * p.second.translation).norm();
}

double rotation_error_deg(const Rigid3& candidate, const std::pair<Rigid3, Rigid3>& p) {
  return rotation_distance_deg(p.first, candidate * p.second);
}

}  // namespace

std::optional<VisitAlignment> align_visits(const std::vector<std::pair<Rigid3, Rigid3>>& pairs) {
  if (pairs.empty()) return std::nullopt;
  std::vector<Rigid3> candidates;
  candidates.reserve(pairs.size());
  for (const auto& p : pairs) candidates.push_back(p.first * p.second.inverse());

  std::size_t medoid = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    double sum = 0.0;
    for (const auto& p : pairs) sum += centre_error(candidates[c], p);
    if (sum < best) {
      best = sum;
      medoid = c;
    }
  }
  const Rigid3& seed = candidates[medoid];
  std::vector<double> centre_errors, rotation_errors;
  for (const auto& p : pairs) {
    centre_errors.push_back(centre_error(seed, p));
    rotation_errors.push_back(rotation_error_deg(seed, p));
  }
  const double centre_gate = std::max(3.0 * median_of(centre_errors), 0.5);
  const double rotation_gate = std::max(3.0 * median_of(rotation_errors), 2.0);

  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (centre_errors[i] > centre_gate || rotation_errors[i] > rotation_gate) continue;
    Eigen::Vector4d q = candidates[i].rotation.coeffs();
    if (q.dot(seed.rotation.coeffs()) < 0.0) q = -q;
    q_sum += q;
    used.push_back(i);
  }
  VisitAlignment out;
  out.frames_paired = pairs.size();
  out.frames_used = used.size();
  Eigen::Quaterniond rotation;
  rotation.coeffs() = q_sum.normalized();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  for (std::size_t i : used) translation += pairs[i].first.translation - rotation * pairs[i].second.translation;
  translation /= static_cast<double>(used.size());
  out.first_from_this.rotation = rotation;
  out.first_from_this.translation = translation;

  double c2 = 0.0, r2 = 0.0;
  for (std::size_t i : used) {
    c2 += std::pow(centre_error(out.first_from_this, pairs[i]), 2);
    r2 += std::pow(rotation_error_deg(out.first_from_this, pairs[i]), 2);
  }
  out.residual_mm = std::sqrt(c2 / static_cast<double>(used.size()));
  out.rotation_spread_deg = std::sqrt(r2 / static_cast<double>(used.size()));
  return out;
}

}  // namespace skinmap::server

#include "engine/fusion/probe_motion.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace skinmap {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

ProbeStep probe_step(const Rigid3& previous_camera_from_world, const Rigid3& camera_from_world,
                     const Rigid3& camera_from_image) {
  const Rigid3 step = camera_from_image.inverse() * previous_camera_from_world * camera_from_world.inverse() *
                      camera_from_image;
  const Eigen::AngleAxisd aa(step.rotation);
  return {aa.angle() * aa.axis(), step.translation};
}

ProbeStep predicted_step(const ProbeStep& last, double last_dt, double dt) {
  const double ratio = last_dt > 0.0 ? dt / last_dt : 1.0;
  return {last.rotation * ratio, last.translation * ratio};
}

PriorSpread measure_prior_spread(const std::vector<std::optional<Rigid3>>& camera_from_world,
                                 const std::vector<double>& times, const Rigid3& camera_from_image) {
  std::vector<double> translation, rotation;
  for (std::size_t i = 2; i < camera_from_world.size() && i < times.size(); ++i) {
    if (!camera_from_world[i] || !camera_from_world[i - 1] || !camera_from_world[i - 2]) continue;
    const ProbeStep last = probe_step(*camera_from_world[i - 2], *camera_from_world[i - 1], camera_from_image);
    const ProbeStep step = probe_step(*camera_from_world[i - 1], *camera_from_world[i], camera_from_image);
    const ProbeStep expected = predicted_step(last, times[i - 1] - times[i - 2], times[i] - times[i - 1]);
    for (int k = 0; k < 3; ++k) {
      translation.push_back(std::abs(step.translation[k] - expected.translation[k]));
      rotation.push_back(std::abs(step.rotation[k] - expected.rotation[k]));
    }
  }
  PriorSpread spread;
  spread.samples = static_cast<int>(translation.size() / 3);
  spread.translation_mm = 1.4826 * median(translation);
  spread.rotation_deg = 1.4826 * median(rotation) * 180.0 / M_PI;
  return spread;
}

}  // namespace skinmap

#include "engine/simulation/probe_hairs.h"

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"
#include "engine/simulation/surface.h"

namespace skinmap::sim {

ProbeHairs::ProbeHairs(std::vector<HairStrand> rest, const Surface& surface, const TransducerFace& face,
                       const std::function<Rigid3(double)>& world_from_camera, double duration_s)
    : rest_(std::move(rest)), face_(face) {
  if (!(duration_s >= 0 && duration_s < 1e5) || !(face.half_x > 0 && face.half_y > 0) || !(face.bow_mm >= 0) ||
      !(face.drag >= 0 && face.drag <= 1)) {
    throw Error(ErrorKind::kInvalidArgument, "follow the hairs under the probe", "face",
                "the face must have a positive size, drag in [0, 1], and the duration be finite");
  }
  const int n = static_cast<int>(std::ceil(duration_s / kStepS)) + 1;
  steps_.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const Rigid3 pose = world_from_camera(k * kStepS);
    const Eigen::Vector2d c = surface.uv(pose * face.centre);
    Eigen::Vector2d ax = surface.uv(pose * (face.centre + Eigen::Vector3d::UnitX())) - c;
    Eigen::Vector2d ay = surface.uv(pose * (face.centre + Eigen::Vector3d::UnitY())) - c;
    ax.normalize();
    // Orthonormal in (u, v): the face is a rigid rectangle on the skin.
    ay = (ay - ay.dot(ax) * ax).normalized();
    steps_.push_back({c, ax, ay});
  }
  // Strands the face never comes near are never touched: skipped at once.
  reached_.assign(rest_.size(), 0);
  const double reach = std::hypot(face.half_x, face.half_y) + face.bow_mm;
  for (std::size_t s = 0; s < rest_.size(); ++s) {
    const std::vector<Eigen::Vector2d>& nodes = rest_[s].nodes;
    if (nodes.empty()) continue;
    const double length = kHairSegmentMm * static_cast<double>(nodes.size());
    for (const Footprint& f : steps_) {
      if ((nodes.front() - f.centre).norm() < reach + length) {
        reached_[s] = 1;
        break;
      }
    }
  }
  // The state every kCheckpointSteps, so that any moment is a few steps from a kept one.
  std::vector<HairStrand> state = rest_;
  checkpoints_.push_back(state);
  for (int k = kCheckpointSteps; k < n; k += kCheckpointSteps) {
    advance(state, k - kCheckpointSteps, k);
    checkpoints_.push_back(state);
  }
}

std::vector<HairStrand> ProbeHairs::at(double t) const {
  const int last = std::clamp(static_cast<int>(std::floor(t / kStepS + 1e-9)), 0, static_cast<int>(steps_.size()) - 1);
  const int c = last / kCheckpointSteps;
  std::vector<HairStrand> out = checkpoints_[static_cast<std::size_t>(c)];
  advance(out, c * kCheckpointSteps, last);
  return out;
}

void ProbeHairs::advance(std::vector<HairStrand>& out, int from, int to) const {
  const double hx = face_.half_x, hy = face_.half_y, bow = face_.bow_mm;
  // How strongly the face holds a point at face coordinates (x, y): fully under the
  // face, fading to nothing across the gel's bow.
  auto grip = [&](double x, double y) {
    const double ox = std::max(0.0, std::abs(x) - hx), oy = std::max(0.0, std::abs(y) - hy);
    if (ox >= bow || oy >= bow) return 0.0;
    const double d = std::sqrt(ox * ox + oy * oy);
    if (d >= bow) return 0.0;
    return bow > 0 ? 1.0 - d / bow : 1.0;
  };
  for (std::size_t s = 0; s < out.size(); ++s) {
    if (!reached_[s]) continue;
    std::vector<Eigen::Vector2d>& p = out[s].nodes;
    const double length = kHairSegmentMm * static_cast<double>(p.size());
    for (int k = from + 1; k <= to; ++k) {
      const Footprint& a = steps_[static_cast<std::size_t>(k - 1)];
      const Footprint& b = steps_[static_cast<std::size_t>(k)];
      const Eigen::Vector2d r = p.front() - a.centre;
      if (std::abs(r.dot(a.ax)) > hx + bow + length || std::abs(r.dot(a.ay)) > hy + bow + length) continue;
      bool moved = false;
      for (std::size_t i = 1; i < p.size(); ++i) {
        const Eigen::Vector2d q = p[i] - a.centre;
        const double x = q.dot(a.ax), y = q.dot(a.ay);
        const double g = grip(x, y);
        if (g <= 0) continue;
        // Carried rigidly with the face from step k - 1 to k, as far as it grips.
        const Eigen::Vector2d carried = b.centre + x * b.ax + y * b.ay;
        p[i] += face_.drag * g * (carried - p[i]);
        moved = true;
      }
      if (!moved) continue;
      // The shaft does not stretch: each segment keeps its length, pulled from the root.
      for (std::size_t i = 1; i < p.size(); ++i) {
        const Eigen::Vector2d d = p[i] - p[i - 1];
        const double len = d.norm();
        if (len > 1e-12) p[i] = p[i - 1] + d * (kHairSegmentMm / len);
      }
    }
  }
}

}  // namespace skinmap::sim

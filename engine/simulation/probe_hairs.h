// Hairs combed by the sliding transducer (issue 5 names "a hair moved by the probe" as
// a cause of tracking loss): a hair shaft lying in the gel under the transducer face,
// or in the gel it pushes ahead of it, is dragged along with the face while its root
// stays in the follicle, so the probe leaves it lying straight in its direction of
// travel; wet with gel it then stays there. Everything is in skin coordinates, so the
// state is the same for every view, and a function of time alone (deterministic).
#pragma once

#include <functional>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"
#include "engine/simulation/skin_texture.h"

namespace skinmap::sim {

class Surface;

// The transducer face in the camera frame: a rectangle on the skin centred at the
// contact point, half_x along the camera's x axis (the transducer array) and half_y
// along its y axis (elevation).
struct TransducerFace {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double half_x = 15.0, half_y = 4.0;
  double bow_mm = 1.5;  // gel pushed ahead and aside of the face drags hairs too, less
  double drag = 0.9;    // fraction of the face's motion a hair under it follows
};

class ProbeHairs {
 public:
  static constexpr double kStepS = 0.02;  // the probe's motion is followed at this step

  // `rest`: the hairs before the scan; `world_from_camera`: the probe's path, followed
  // over [0, duration_s].
  ProbeHairs(std::vector<HairStrand> rest, const Surface& surface, const TransducerFace& face,
             const std::function<Rigid3(double)>& world_from_camera, double duration_s);

  // The hairs at time t (clamped to [0, duration]), after the probe's motion so far.
  std::vector<HairStrand> at(double t) const;
  const std::vector<HairStrand>& rest() const { return rest_; }

 private:
  struct Footprint {
    Eigen::Vector2d centre, ax, ay;  // in (u, v): the face's centre and unit axes
  };
  // Moves the strands from their state at step `from` to that at step `to`.
  void advance(std::vector<HairStrand>& strands, int from, int to) const;

  static constexpr int kCheckpointSteps = 50;  // states kept every second
  std::vector<HairStrand> rest_;
  std::vector<Footprint> steps_;  // at k * kStepS
  std::vector<std::vector<HairStrand>> checkpoints_;  // at k * kCheckpointSteps
  std::vector<char> reached_;     // per strand: does the face ever come near it
  TransducerFace face_;
};

}  // namespace skinmap::sim

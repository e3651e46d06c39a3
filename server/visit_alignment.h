// The rigid transform between two visits' world frames, from the same session's frames
// posed in both: this visit's own SLAM poses (B_i = T_thisworld_camera) and the poses
// relocalization found for the same frames in the first visit's map
// (A_i = T_firstworld_camera).
//
// Method: every frame gives a candidate C_i = A_i B_i^-1 (T_firstworld_thisworld). The
// medoid candidate (least summed camera-centre disagreement over all frames) seeds the
// fit; frames whose camera centre, mapped by the medoid, lies more than
// max(3 x median, 0.5 mm) from its relocalized centre, or whose rotation differs by more
// than max(3 x median, 2 deg), are dropped as relocalization failures. The result is the
// mean of the remaining candidates: sign-aligned quaternion mean (the chordal L2 mean
// for nearby rotations), then the translation that best maps this visit's camera
// centres onto the relocalized ones under that rotation. Both poses must be metric (mm).
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include "engine/geometry/rigid3.h"

namespace skinmap::server {

struct VisitAlignment {
  Rigid3 first_from_this;  // T_firstworld_thisworld
  std::size_t frames_paired = 0;
  std::size_t frames_used = 0;
  double residual_mm = 0.0;         // RMS camera-centre disagreement over the frames used
  double rotation_spread_deg = 0.0;  // RMS rotation disagreement over the frames used
};

// pairs[i] = {A_i, B_i}. Nothing when no frame is paired.
std::optional<VisitAlignment> align_visits(const std::vector<std::pair<Rigid3, Rigid3>>& pairs);

}  // namespace skinmap::server

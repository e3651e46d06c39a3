// Retrieved correspondences voted by the keyframes that saw their points: a frame shows
// one patch of skin, so its true correspondences fall on points seen by one group of
// covisible keyframes, while descriptor look-alikes scatter over the whole map. Only
// matches on points seen from the best-voted keyframe's neighbourhood are kept (the
// idea of ORB-SLAM's relocalization candidates, applied after retrieval).
#pragma once

#include <string>
#include <vector>

#include "engine/slam/guided_matching.h"
#include "engine/slam/skin_map.h"

namespace skinmap {

struct CovisibilityVoteOptions {
  bool enabled = false;
  // The best-voted keyframe's neighbours: keyframes sharing this many points with it,
  int min_shared_points = 10;
  // ... and keyframes whose own votes reach this fraction of its votes.
  double min_vote_fraction = 0.1;

  std::string check() const;
};

// Per keyframe, the number of matches whose point it observes.
std::vector<int> keyframe_votes(const SkinMap& map, const std::vector<PointMatch>& matches);

// `matches` whose points some keyframe of the winning neighbourhood observes, in their
// order; all of them when the vote is disabled or nobody voted.
std::vector<PointMatch> keep_covisible_matches(const SkinMap& map, const std::vector<PointMatch>& matches,
                                               const CovisibilityVoteOptions& options);

}  // namespace skinmap

#include "engine/slam/covisibility_vote.h"

#include <algorithm>

namespace skinmap {

std::string CovisibilityVoteOptions::check() const {
  if (min_shared_points < 1) return "min_shared_points must be at least 1";
  if (!(min_vote_fraction > 0.0 && min_vote_fraction <= 1.0)) return "min_vote_fraction must be in (0, 1]";
  return {};
}

std::vector<int> keyframe_votes(const SkinMap& map, const std::vector<PointMatch>& matches) {
  std::vector<int> votes(static_cast<std::size_t>(map.keyframe_count()), 0);
  for (const PointMatch& m : matches) {
    for (const MapObservation& o : map.point(m.point).observations) ++votes[static_cast<std::size_t>(o.keyframe)];
  }
  return votes;
}

namespace {

// Per keyframe, whether it is the most voted keyframe or one of its neighbours.
std::vector<char> winning_neighbourhood(const SkinMap& map, const std::vector<PointMatch>& matches,
                                        const CovisibilityVoteOptions& options) {
  const std::vector<int> votes = keyframe_votes(map, matches);
  const auto winner = std::max_element(votes.begin(), votes.end());  // first of equals: deterministic
  if (winner == votes.end() || *winner == 0) return {};
  const int best = static_cast<int>(winner - votes.begin());
  std::vector<int> shared(votes.size(), 0);
  for (int p : map.keyframe(best).point_of_keypoint) {
    if (p < 0 || !map.point(p).valid) continue;
    for (const MapObservation& o : map.point(p).observations) ++shared[static_cast<std::size_t>(o.keyframe)];
  }
  std::vector<char> neighbour(votes.size(), 0);
  for (std::size_t k = 0; k < votes.size(); ++k) {
    neighbour[k] = static_cast<int>(k) == best || shared[k] >= options.min_shared_points ||
                   votes[k] >= options.min_vote_fraction * *winner;
  }
  return neighbour;
}

bool seen_from(const SkinMap& map, int p, const std::vector<char>& keyframes) {
  const auto& seen = map.point(p).observations;
  return std::any_of(seen.begin(), seen.end(),
                     [&](const MapObservation& o) { return keyframes[static_cast<std::size_t>(o.keyframe)] != 0; });
}

}  // namespace

std::vector<PointMatch> keep_covisible_matches(const SkinMap& map, const std::vector<PointMatch>& matches,
                                               const CovisibilityVoteOptions& options) {
  if (!options.enabled) return matches;
  const std::vector<char> neighbourhood = winning_neighbourhood(map, matches, options);
  if (neighbourhood.empty()) return matches;
  std::vector<PointMatch> kept;
  kept.reserve(matches.size());
  for (const PointMatch& m : matches) {
    if (seen_from(map, m.point, neighbourhood)) kept.push_back(m);
  }
  return kept;
}

}  // namespace skinmap

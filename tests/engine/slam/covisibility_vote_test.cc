#include "engine/slam/covisibility_vote.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

// A sweep's keyframes: keyframe k sees points 10k .. 10k + 39, so neighbours share 30,
// 20 and 10 points and keyframes four or more apart share none.
SkinMap strip_map(int keyframes) {
  SkinMap map;
  const int points = 10 * keyframes + 30;
  for (int k = 0; k < keyframes; ++k) {
    Keyframe frame;
    for (int i = 0; i < 40; ++i) {
      frame.features.keypoints.emplace_back(0.f, 0.f, 1.f);
      frame.features.undistorted.emplace_back(0.0, 0.0);
      frame.features.descriptors.push_back(cv::Mat::zeros(1, 128, CV_32F));
    }
    map.add_keyframe(std::move(frame));
  }
  for (int p = 0; p < points; ++p) map.add_point(Eigen::Vector3d::Zero());
  for (int k = 0; k < keyframes; ++k) {
    for (int i = 0; i < 40; ++i) map.add_observation(10 * k + i, k, i);
  }
  return map;
}

std::vector<PointMatch> matches_on(int first, int last, std::vector<PointMatch> add_to = {}) {
  for (int p = first; p <= last; ++p) add_to.push_back({p, static_cast<int>(add_to.size()), 100.0f});
  return add_to;
}

std::vector<int> points_of(const std::vector<PointMatch>& matches) {
  std::vector<int> points;
  for (const PointMatch& m : matches) points.push_back(m.point);
  return points;
}

CovisibilityVoteOptions enabled() {
  CovisibilityVoteOptions o;
  o.enabled = true;
  return o;
}

TEST(CovisibilityVote, CountsEachMatchForEveryKeyframeThatSawItsPoint) {
  const SkinMap map = strip_map(12);
  const std::vector<int> votes = keyframe_votes(map, matches_on(50, 89));
  EXPECT_EQ(votes[5], 40);
  EXPECT_EQ(votes[4], 30);
  EXPECT_EQ(votes[6], 30);
  EXPECT_EQ(votes[2], 10);
  EXPECT_EQ(votes[1], 0);
  EXPECT_EQ(votes[9], 0);
}

TEST(CovisibilityVote, DropsLookAlikesOnSkinFarFromTheWinningKeyframes) {
  const SkinMap map = strip_map(12);
  // The frame sees keyframe 5's skin (40 votes); three look-alikes each at both ends of
  // the sweep give their keyframes 3 votes, under a tenth of the winner's.
  std::vector<PointMatch> matches = matches_on(0, 2, matches_on(50, 89, matches_on(140, 142)));
  const std::vector<PointMatch> kept = keep_covisible_matches(map, matches, enabled());
  EXPECT_EQ(points_of(kept), points_of(matches_on(50, 89)));
  EXPECT_EQ(kept.front().keypoint, 3);  // order and keypoints kept
}

TEST(CovisibilityVote, KeepsEverythingWhenDisabledOrWithoutVotes) {
  const SkinMap map = strip_map(12);
  const std::vector<PointMatch> matches = matches_on(0, 5, matches_on(50, 89));
  EXPECT_EQ(points_of(keep_covisible_matches(map, matches, CovisibilityVoteOptions{})), points_of(matches));
  EXPECT_TRUE(keep_covisible_matches(map, {}, enabled()).empty());
}

TEST(CovisibilityVote, AStronglyVotedKeyframeOutsideTheNeighbourhoodKeepsItsMatches) {
  const SkinMap map = strip_map(12);
  // Keyframe 0 collects 30 votes, three quarters of the winner's (keyframe 5, 40), and
  // shares no point with it: a second patch of the same view, kept.
  const std::vector<PointMatch> matches = matches_on(0, 29, matches_on(50, 89));
  EXPECT_EQ(keep_covisible_matches(map, matches, enabled()).size(), 70u);
  // Requiring the winner's full count, only points that keyframe 2 (a neighbour of 5:
  // 10 shared points) also saw survive from that end.
  CovisibilityVoteOptions strict = enabled();
  strict.min_vote_fraction = 1.0;
  EXPECT_EQ(points_of(keep_covisible_matches(map, matches, strict)), points_of(matches_on(20, 29, matches_on(50, 89))));
}

TEST(CovisibilityVote, RefusesBadOptions) {
  EXPECT_TRUE(CovisibilityVoteOptions{}.check().empty());
  CovisibilityVoteOptions o;
  o.min_shared_points = 0;
  EXPECT_NE(o.check().find("min_shared_points"), std::string::npos);
  o = {};
  o.min_vote_fraction = 0.0;
  EXPECT_NE(o.check().find("min_vote_fraction"), std::string::npos);
  o.min_vote_fraction = 1.5;
  EXPECT_NE(o.check().find("min_vote_fraction"), std::string::npos);
}

}  // namespace
}  // namespace skinmap

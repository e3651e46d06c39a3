#include "engine/slam/frame_tracker.h"

#include "engine/features/feature_extractor.h"
#include "tests/engine/slam/simulated_slam_run.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

struct RetrievalTotals {
  int frames = 0, found = 0, descriptor_matches = 0, retrieved = 0, consistent = 0;
  double precision() const { return retrieved > 0 ? static_cast<double>(consistent) / retrieved : 0.0; }
};

// Every `step`-th frame of `visit` not flagged in `skip`, localised by retrieval alone.
RetrievalTotals relocalize_every(const SkinMap& map, const sim::SimulatedScene& visit, const std::vector<char>& skip,
                                 const RetrievalOptions& retrieval, std::size_t step) {
  const FeatureExtractor extractor(slam_feature_defaults(), visit.camera());
  const MapDescriptorIndex index(map, retrieval);
  const ViewGeometry view{visit.camera().K(), visit.camera().width(), visit.camera().height()};
  RetrievalTotals t;
  for (std::size_t i = 0; i < visit.frame_count(); i += step) {
    if (skip[i]) continue;
    const FrameLocalization loc =
        relocalize_frame(map, index, extractor.extract(visit.render_camera(i)), view, TrackingOptions{}, false);
    ++t.frames;
    if (!loc.tracked) continue;
    ++t.found;
    t.descriptor_matches += loc.descriptor_matches;
    t.retrieved += loc.retrieved;
    t.consistent += loc.retrieved_inliers;
  }
  return t;
}

// Frames of the mapped sweep itself (keyframes left out, as the thesis measures): what
// the descriptors accept includes look-alikes from elsewhere on the mapped skin; the
// vote drops them and leaves the correspondences the pose agrees with.
TEST(FrameRelocalization, TheCovisibilityVoteDropsLookAlikesAndKeepsWhatThePoseAgreesWith) {
  sim::SimulationOptions options;
  options.seed = 8;
  options.path.length_mm = 60.0;
  const sim::SimulatedScene scene(options);
  const SimulatedSlamRun run = run_slam_on(scene, SlamOptions{});
  ASSERT_GE(run.tracked, scene.frame_count() - 1);
  std::vector<char> keyframe(scene.frame_count(), 0);
  for (const Keyframe& k : run.slam.map.keyframes()) keyframe[k.frame_index] = 1;

  RetrievalOptions plain;
  plain.checks = 512;
  RetrievalOptions voted = plain;
  voted.vote.enabled = true;
  const RetrievalTotals without = relocalize_every(run.slam.map, scene, keyframe, plain, 4);
  const RetrievalTotals with = relocalize_every(run.slam.map, scene, keyframe, voted, 4);
  ASSERT_GE(with.frames, 8);
  EXPECT_EQ(with.found, with.frames);
  EXPECT_EQ(without.found, without.frames);
  EXPECT_EQ(without.retrieved, without.descriptor_matches);  // off: nothing dropped
  const int dropped = with.descriptor_matches - with.retrieved;
  EXPECT_GT(dropped, 0.01 * with.descriptor_matches);
  EXPECT_GT(with.precision(), without.precision() + 0.01) << with.precision() << " vs " << without.precision();
  // Of what it dropped, at most a tenth agreed with the pose.
  EXPECT_LE(without.consistent - with.consistent, dropped / 10) << with.consistent << " vs " << without.consistent;
}

}  // namespace
}  // namespace skinmap

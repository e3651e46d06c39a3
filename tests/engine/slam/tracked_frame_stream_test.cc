#include "engine/slam/tracked_frame_stream.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/geometry/trajectory_error.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/simulation/simulator.h"
#include "engine/slam/skin_slam.h"
#include "tests/engine/slam/simulated_slam_run.h"

namespace skinmap {
namespace {

TEST(TrackedFrameStream, GivesEveryFrameDescribedFeaturesWithSiftOnFewFramesAndRepeats) {
  const sim::SimulatedScene scene(limb_sweep(25.0));
  const SlamOptions defaults;
  std::vector<FrameFeatures> first;
  std::size_t sift_frames = 0;
  for (int run = 0; run < 2; ++run) {
    sim::SceneCameraFrames frames(scene);
    TrackedFrameStream stream(frames, defaults.features, defaults.tracks, scene.camera(), nullptr);
    ASSERT_EQ(stream.size(), scene.frame_count());
    for (std::size_t i = 0; i < stream.size(); ++i) {
      const FrameFeatures& f = stream.at(i).features;
      ASSERT_GE(f.size(), 80u) << "frame " << i;
      ASSERT_EQ(f.descriptors.rows, static_cast<int>(f.size()));
      ASSERT_EQ(f.undistorted.size(), f.size());
      if (run == 0) {
        first.push_back(f);
      } else {
        // The stream's thread changes when a frame is ready, never what it holds.
        ASSERT_EQ(f.size(), first[i].size()) << "frame " << i;
        for (std::size_t k = 0; k < f.size(); ++k) ASSERT_EQ(f.undistorted[k], first[i].undistorted[k]);
        ASSERT_EQ(cv::norm(f.descriptors, first[i].descriptors, cv::NORM_INF), 0.0);
      }
      stream.release_before(i);
    }
    sift_frames = stream.sift_frames();
  }
  EXPECT_LE(sift_frames, scene.frame_count() / 4);
}

TEST(TrackedFrameStream, MarkerSearchOnItsOwnThreadLeavesTheFeaturesAlone) {
  const sim::SimulatedScene scene(limb_sweep(25.0));
  const SlamOptions defaults;
  sim::SceneCameraFrames plain_frames(scene), marker_frames(scene);
  TrackedFrameStream plain(plain_frames, defaults.features, defaults.tracks, scene.camera(), nullptr);
  TrackedFrameStream with_marker(marker_frames, defaults.features, defaults.tracks, scene.camera(), &defaults.marker);
  int sightings = 0;
  for (std::size_t i = 0; i < plain.size(); ++i) {
    const FrameFeatures& a = plain.at(i).features;
    const StreamedFrame& b = with_marker.at(i);
    sightings += b.marker ? 1 : 0;
    ASSERT_EQ(a.size(), b.features.size()) << "frame " << i;
    for (std::size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a.undistorted[k], b.features.undistorted[k]) << "frame " << i;
  }
  EXPECT_GT(sightings, 0);
}

TEST(TrackedFrameStream, RefusesAReleasedFrameNamingIt) {
  const sim::SimulatedScene scene(limb_sweep(25.0));
  sim::SceneCameraFrames frames(scene);
  const SlamOptions defaults;
  TrackedFrameStream stream(frames, defaults.features, defaults.tracks, scene.camera(), nullptr);
  stream.at(3);
  stream.release_before(3);
  try {
    stream.at(1);
    FAIL() << "a released frame was given";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace skinmap

#include "engine/slam/probe_contact.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "tests/engine/slam/synthetic_scene.h"

namespace skinmap {
namespace {

// The synthetic scene's skin height below the cameras (synthetic_scene.h).
double skin_z(double x, double y) { return 27.5 + 0.8 * std::sin(0.2 * x) * std::cos(0.15 * y); }

// Cameras sweeping along x over the scene's skin (x -12..22 mm), observing every point
// with 0.3 px noise; the face 12 mm ahead of the camera along the sweep, pressed `press`
// mm into the skin.
struct ContactScene {
  SkinMap map;
  Eigen::Vector3d face;
  std::vector<Rigid3> truth;
};

// `sparse_camera` (if >= 0) sees only a strip of skin across the sweep (within 1.5 mm of
// its axis along it): its height is fixed by the strip's length, but a tilt about the
// strip (the lateral axis) cannot be told from none.
ContactScene contact_scene(int cameras, double press, std::mt19937& rng, int sparse_camera = -1) {
  ContactScene scene;
  const Eigen::Matrix3d K = testing::rig_K();
  const auto points = testing::skin_points(1200, 9);
  std::normal_distribution<double> pixel_noise(0.0, 0.3);
  scene.face = Eigen::Vector3d(12.0, 0.0, 27.5);
  for (int c = 0; c < cameras; ++c) {
    Keyframe k;
    k.frame_index = static_cast<std::size_t>(c);
    // The probe rides on the skin: each camera raised or lowered so that its face is
    // pressed `press` into the skin.
    Rigid3 world_from_camera = testing::sweep_camera(c).inverse();
    const Eigen::Vector3d face = world_from_camera * scene.face;
    world_from_camera.translation.z() += skin_z(face.x(), face.y()) + press - face.z();
    k.camera_from_world = world_from_camera.inverse();
    scene.truth.push_back(k.camera_from_world);
    for (const Eigen::Vector3d& X : points) {
      const Eigen::Vector2d pixel =
          (K * (k.camera_from_world * X)).hnormalized() + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng));
      k.features.keypoints.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()), 4.0f);
      k.features.undistorted.push_back(pixel);
    }
    k.features.descriptors = cv::Mat::zeros(static_cast<int>(points.size()), 128, CV_32F);
    scene.map.add_keyframe(std::move(k));
  }
  for (std::size_t p = 0; p < points.size(); ++p) {
    const int index = scene.map.add_point(points[p]);
    for (int c = 0; c < cameras; ++c) {
      const Eigen::Vector3d in_camera = scene.truth[static_cast<std::size_t>(c)] * points[p];
      if (c == sparse_camera && std::abs(in_camera.x()) > 1.5) continue;
      scene.map.add_observation(index, c, static_cast<int>(p));
    }
  }
  return scene;
}

TEST(ProbeContact, TheFaceIsTheUltrasoundImagesTopCentreInTheCamera) {
  Rigid3 camera_from_image;  // the simulator's rig: image x along camera x, depth along camera z
  camera_from_image.rotation = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX());
  camera_from_image.translation = Eigen::Vector3d(-14.95, 42.0, 27.5);
  const Eigen::Vector3d face = transducer_face_centre(camera_from_image, 300, 0.1);
  EXPECT_NEAR(face.x(), 0.0, 1e-12);
  EXPECT_NEAR(face.y(), 42.0, 1e-12);
  EXPECT_NEAR(face.z(), 27.5, 1e-12);
}

TEST(ProbeContact, SitesAreKeyframesWithTheFaceOverMappedSkinAndTheirDepthIsThePress) {
  std::mt19937 rng(1);
  ContactScene scene = contact_scene(10, 0.4, rng);
  // Faces at x = 12..25.5 mm; the mapped skin ends at 22 mm, so the last faces are
  // beside its edge, not over it.
  const std::vector<ContactSite> sites = find_contact_sites(scene.map, scene.face, ProbeContactOptions{});
  ASSERT_GE(sites.size(), 7u);
  EXPECT_LE(sites.size(), 8u);
  for (std::size_t i = 0; i < sites.size(); ++i) EXPECT_EQ(sites[i].keyframe, static_cast<int>(i));
  const std::vector<double> depths = contact_depths(scene.map, scene.face, sites);
  for (std::size_t i = 0; i < sites.size(); ++i) {
    EXPECT_NEAR(depths[i], 0.4, 0.05) << "site " << i;
    EXPECT_GT(sites[i].normal.dot(-Eigen::Vector3d::UnitZ()), 0.97);  // towards the cameras
  }
}

TEST(ProbeContact, TheTermsPullAKeyframeTiltedWithinItsViewsAmbiguityBackOntoTheSkin) {
  std::mt19937 rng(2);
  ContactScene scene = contact_scene(6, 0.4, rng, 3);
  // Camera 3 is tilted 1 deg about its lateral axis, pivoting on the skin under it, and
  // sees its small patch exactly from there: reprojection holds it tilted, while its
  // face, 12 mm away, sinks 0.21 mm deeper than the others'.
  Rigid3 pivot;
  pivot.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d centre(0.0, 0.0, 27.5);
  pivot.translation = centre - pivot.rotation * centre;
  const Rigid3 tilted = pivot * scene.truth[3];
  const Eigen::Matrix3d K = testing::rig_K();
  Keyframe& key = scene.map.keyframe(3);
  for (std::size_t p = 0; p < key.features.undistorted.size(); ++p) {
    key.features.undistorted[p] = (K * (tilted * scene.map.point(static_cast<int>(p)).position)).hnormalized();
  }
  key.camera_from_world = tilted;
  const std::vector<ContactSite> sites = find_contact_sites(scene.map, scene.face, ProbeContactOptions{});
  ASSERT_EQ(sites.size(), 6u);
  const BundleAdjustmentOptions bundle;
  SkinMap without = scene.map;
  adjust_whole_map(without, K, bundle);
  ProbeContactOptions options;  // a firm hold, to see the pull clearly
  options.sigma_mm = 0.02;
  options.huber_sigmas = 100.0;
  ProbeContactTerms terms(sites, scene.face, options, 0.0);
  adjust_whole_map(scene.map, K, bundle, &terms);
  EXPECT_EQ(terms.used_sites(), static_cast<int>(sites.size()));

  const double tilt_without = rotation_distance_deg(without.keyframe(3).camera_from_world, scene.truth[3]);
  const double tilt_with = rotation_distance_deg(scene.map.keyframe(3).camera_from_world, scene.truth[3]);
  EXPECT_GT(tilt_without, 0.5);
  EXPECT_LT(tilt_with, 0.5 * tilt_without);
  EXPECT_NEAR(terms.depth_mm(), 0.4, 0.1);
  // The well-seen keyframes stay where their views put them.
  EXPECT_LT(rotation_distance_deg(scene.map.keyframe(4).camera_from_world, scene.truth[4]), 0.05);
}

}  // namespace
}  // namespace skinmap

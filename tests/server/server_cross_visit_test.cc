// Cross-visit relocalization through the real server: two visits of one simulated
// patient are uploaded; the second visit's reconstruct job relocalizes it against the
// first visit's skin map and stores the visit-to-visit transform. The simulator renders
// both visits in one world frame, so the true transform follows from the ground truth.
#include <gtest/gtest.h>

#include <algorithm>

#include "engine/geometry/rigid3.h"
#include "engine/io/archive_write.h"
#include "engine/io/metaimage.h"
#include "storage/sha256.h"
#include "tests/server/platform_fixture.h"
#include "tests/tools/run_command.h"

namespace skinmap::testing {
namespace {

struct VisitBundle {
  std::string bytes;
  std::vector<Rigid3> truth;  // T_simworld_camera per frame
};

VisitBundle simulate_visit(const TempDir& dir, int visit) {
  const auto session = dir / ("visit" + std::to_string(visit));
  const CommandResult r = run_skinmap({"-q", "simulate", "--out", session.string(), "--seed", "2", "--visit",
                                       std::to_string(visit), "--length-mm", "15"});
  if (r.exit_code != 0) throw std::runtime_error("simulate failed: " + r.err);
  const auto tar = dir / ("visit" + std::to_string(visit) + ".tar");
  write_bundle_archive(session, tar, BundleArchiveFormat::kTar);
  VisitBundle b;
  b.bytes = read_text_file(tar);
  const nlohmann::json truth = nlohmann::json::parse(read_text_file(session / "ground_truth.json"));
  for (const auto& m : truth["T_world_camera"]) {
    b.truth.push_back(Rigid3::from_row_major16(m.get<std::vector<double>>(), 1e-5));
  }
  return b;
}

std::string get(Platform& p, const std::string& token, const std::string& target, int expect = 200) {
  const HttpReply r = p.http().request("GET", target, "", bearer(token));
  EXPECT_EQ(r.status, expect) << target << ": " << r.body;
  return r.body;
}

// Uploads `bytes` to `visit_id` with a reconstruct job queued and waits for it.
std::int64_t upload_and_reconstruct(Platform& p, std::int64_t visit_id, const std::string& bytes) {
  const HttpReply declared = p.declare_upload(p.token_a, visit_id, bytes, "reconstruct");
  EXPECT_EQ(declared.status, 201) << declared.body;
  const HttpReply done = p.put_chunks(p.token_a, declared.json()["id"], bytes, 0, 1 << 20);
  EXPECT_EQ(done.status, 201) << done.body;
  const std::int64_t job = done.json()["job"]["id"];
  const nlohmann::json finished = p.wait_for_job(p.token_a, job, 300);
  EXPECT_EQ(finished["state"], "succeeded") << finished.dump();
  return job;
}

std::map<std::string, nlohmann::json> artifacts_by_name(Platform& p, std::int64_t job) {
  std::map<std::string, nlohmann::json> out;
  const nlohmann::json listed =
      nlohmann::json::parse(get(p, p.token_a, "/api/v1/jobs/" + std::to_string(job) + "/artifacts"));
  for (const auto& a : listed["artifacts"]) out[a.value("name", "")] = a;
  return out;
}

std::map<std::size_t, Rigid3> tracked_poses(Platform& p, const nlohmann::json& artifact) {
  const nlohmann::json poses = nlohmann::json::parse(
      get(p, p.token_a, "/api/v1/artifacts/" + std::to_string(artifact["id"].get<long>()) + "/content"));
  EXPECT_EQ(poses["scale"], "metric");
  std::map<std::size_t, Rigid3> out;
  for (const auto& f : poses["frames"]) {
    if (f["tracked"]) out[f["index"]] = Rigid3::from_row_major16(f["T_world_camera"].get<std::vector<double>>(), 1e-5);
  }
  return out;
}

// T_simworld_slamworld from the frames the visit's own reconstruction tracked: the
// pose of the first tracked frame (the SLAM world is a keyframe's camera frame, so any
// frame gives it up to the tracking error).
Rigid3 sim_from_slam(const std::map<std::size_t, Rigid3>& slam, const std::vector<Rigid3>& truth) {
  const auto& [index, pose] = *slam.begin();
  return truth.at(index) * pose.inverse();
}

TEST(ServerCrossVisit, ASecondVisitIsAlignedToTheFirstVisitsSkinMap) {
  TempDir dir("skinmap-cross-visit");
  const VisitBundle first = simulate_visit(dir, 1);
  const VisitBundle second = simulate_visit(dir, 2);
  Platform p;
  const std::int64_t v1 = p.new_visit(p.token_a, "CROSS-1");
  const std::int64_t patient =
      nlohmann::json::parse(get(p, p.token_a, "/api/v1/visits/" + std::to_string(v1)))["patient_id"];
  const HttpReply v2_reply = p.http().request("POST", "/api/v1/patients/" + std::to_string(patient) + "/visits",
                                              nlohmann::json{{"label", "follow-up"}}.dump(), bearer(p.token_a));
  ASSERT_EQ(v2_reply.status, 201) << v2_reply.body;
  const std::int64_t v2 = v2_reply.json()["id"];

  const std::int64_t job1 = upload_and_reconstruct(p, v1, first.bytes);
  // Only the first visit mapped: a skin map row, no transform.
  nlohmann::json maps = nlohmann::json::parse(get(p, p.token_a, "/api/v1/patients/" + std::to_string(patient) + "/skin-maps"));
  ASSERT_EQ(maps["skin_maps"].size(), 1u) << maps.dump();
  EXPECT_EQ(maps["skin_maps"][0]["visit_id"], v1);
  EXPECT_GT(maps["skin_maps"][0]["point_count"].get<int>(), 50);
  EXPECT_GE(maps["skin_maps"][0]["keyframes"].size(), 2u);
  EXPECT_TRUE(maps["visit_transforms"].empty());

  const std::int64_t job2 = upload_and_reconstruct(p, v2, second.bytes);
  maps = nlohmann::json::parse(get(p, p.token_a, "/api/v1/patients/" + std::to_string(patient) + "/skin-maps"));
  ASSERT_EQ(maps["skin_maps"].size(), 2u) << maps.dump();
  ASSERT_EQ(maps["visit_transforms"].size(), 1u) << maps.dump();
  const nlohmann::json listed =
      nlohmann::json::parse(get(p, p.token_a, "/api/v1/visits/" + std::to_string(v2) + "/visit-transforms"));
  ASSERT_EQ(listed["visit_transforms"].size(), 1u) << listed.dump();
  const nlohmann::json t = listed["visit_transforms"][0];
  EXPECT_EQ(t["from_visit_id"], v2);
  EXPECT_EQ(t["to_visit_id"], v1);
  EXPECT_EQ(t["job_id"], job2);
  const Rigid3 stored = Rigid3::from_row_major16(t["transform"].get<std::vector<double>>(), 1e-6);

  // The truth: T_slam1_slam2 = T_slam1_sim T_sim_slam2.
  const auto a1 = artifacts_by_name(p, job1);
  const auto a2 = artifacts_by_name(p, job2);
  ASSERT_TRUE(a1.count("poses.json") && a2.count("poses.json")) << a1.size() << " " << a2.size();
  const auto slam1 = tracked_poses(p, a1.at("poses.json"));
  const auto slam2 = tracked_poses(p, a2.at("poses.json"));
  ASSERT_FALSE(slam1.empty());
  ASSERT_FALSE(slam2.empty());
  const Rigid3 truth = sim_from_slam(slam1, first.truth).inverse() * sim_from_slam(slam2, second.truth);
  const double dt = translation_distance(stored, truth);
  const double dr = rotation_distance_deg(stored, truth);
  std::printf("visit transform vs truth: %.3f mm, %.3f deg; |truth translation| %.2f mm; residual %.3f mm\n", dt, dr,
              truth.translation.norm(), t["residual_mm"].get<double>());
  // Measured 0.99 mm, 2.05 deg (the "truth" itself carries one frame's SLAM error).
  EXPECT_LT(dt, 1.5);
  EXPECT_LT(dr, 3.0);
  EXPECT_LT(t["residual_mm"].get<double>(), 1.0);

  // The second visit's poses in the first visit's frame, slice for slice.
  ASSERT_TRUE(a2.count("first_visit_poses.json") && a2.count("first_visit_relocalization.json"));
  EXPECT_EQ(t["poses_artifact_id"], a2.at("first_visit_poses.json")["id"]);
  const auto in_first = tracked_poses(p, a2.at("first_visit_poses.json"));
  const Rigid3 slam1_from_sim = sim_from_slam(slam1, first.truth).inverse();
  double worst = 0.0;
  for (const auto& [index, pose] : in_first) worst = std::max(worst, translation_distance(pose, slam1_from_sim * second.truth.at(index)));
  std::printf("second visit in the first visit's frame: %zu frames, worst camera centre error %.3f mm\n",
              in_first.size(), worst);
  EXPECT_EQ(in_first.size(), slam2.size());
  EXPECT_LT(worst, 2.0);

  // The second visit's volume in the first visit's frame: the same voxels, placed by the
  // stored transform exactly, and so where the truth puts them up to the transform's error.
  ASSERT_TRUE(a2.count("first_visit_volume.mha") && a2.count("volume.mha"));
  TempDir vols("skinmap-cross-visit-volumes");
  auto download = [&](const nlohmann::json& artifact, const std::string& name) {
    write_text_file(vols / name, get(p, p.token_a, "/api/v1/artifacts/" + std::to_string(artifact["id"].get<long>()) + "/content"));
    return read_volume_mha(vols / name);
  };
  const Volume8 own_volume = download(a2.at("volume.mha"), "own.mha");
  const Volume8 first_frame_volume = download(a2.at("first_visit_volume.mha"), "first.mha");
  EXPECT_EQ(first_frame_volume.voxels, own_volume.voxels);
  auto voxel_world = [](const Volume8& v, const Eigen::Vector3d& ijk) {
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> d(v.direction.data());
    return Eigen::Vector3d(Eigen::Vector3d(v.offset.data()) +
                           d * Eigen::Vector3d(ijk.x() * v.spacing[0], ijk.y() * v.spacing[1], ijk.z() * v.spacing[2]));
  };
  double exact = 0.0, vs_truth = 0.0;
  for (const Eigen::Vector3d& corner : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(own_volume.dims[0] - 1, own_volume.dims[1] - 1, own_volume.dims[2] - 1),
                                      Eigen::Vector3d(own_volume.dims[0] / 2, own_volume.dims[1] / 2, own_volume.dims[2] / 2)}) {
    const Eigen::Vector3d own_point = voxel_world(own_volume, corner);
    const Eigen::Vector3d placed = voxel_world(first_frame_volume, corner);
    exact = std::max(exact, (placed - stored * own_point).norm());
    vs_truth = std::max(vs_truth, (placed - truth * own_point).norm());
  }
  std::printf("first-visit-frame volume: voxels placed %.2g mm from the stored transform, %.3f mm from the truth\n", exact,
              vs_truth);
  EXPECT_LT(exact, 1e-6);
  // The transform's error at the volume: its translation error plus the rotation error over
  // the volume's reach from the origin of the frame.
  const double reach = (voxel_world(own_volume, Eigen::Vector3d(own_volume.dims[0], own_volume.dims[1], own_volume.dims[2])) -
                        Eigen::Vector3d(own_volume.offset.data())).norm() +
                       Eigen::Vector3d(own_volume.offset.data()).norm();
  EXPECT_LT(vs_truth, dt + reach * dr * M_PI / 180.0 + 1e-6);
  EXPECT_LT(vs_truth, 3.0);

  // Another clinic sees none of it.
  get(p, p.token_b, "/api/v1/patients/" + std::to_string(patient) + "/skin-maps", 404);
  get(p, p.token_b, "/api/v1/patients/" + std::to_string(patient) + "/visit-transforms", 404);
  get(p, p.token_b, "/api/v1/visits/" + std::to_string(v2) + "/visit-transforms", 404);

  // An explicit relocalize job of the second session against the first visit's map.
  const std::int64_t session2 = nlohmann::json::parse(get(p, p.token_a, "/api/v1/jobs/" + std::to_string(job2)))["session_id"];
  const HttpReply queued = p.http().request(
      "POST", "/api/v1/jobs",
      nlohmann::json{{"session_id", session2}, {"kind", "relocalize"}, {"params", {{"map_visit_id", v1}}}}.dump(),
      bearer(p.token_a));
  ASSERT_EQ(queued.status, 201) << queued.body;
  const std::int64_t job3 = queued.json()["id"];
  ASSERT_EQ(p.wait_for_job(p.token_a, job3, 300)["state"], "succeeded");
  const auto a3 = artifacts_by_name(p, job3);
  ASSERT_TRUE(a3.count("poses.json") && a3.count("report.json"));
  const nlohmann::json report = nlohmann::json::parse(
      get(p, p.token_a, "/api/v1/artifacts/" + std::to_string(a3.at("report.json")["id"].get<long>()) + "/content"));
  EXPECT_EQ(report["method"], "relocalize");
  EXPECT_EQ(report["retrieval"].size(), in_first.size());
  EXPECT_GT(report["mean_precision"].get<double>(), 0.2);
  EXPECT_GE(4 * tracked_poses(p, a3.at("poses.json")).size(), 3 * in_first.size());  // measured 23 of 24
}

}  // namespace
}  // namespace skinmap::testing

#include "engine/pipelines/slam_report.h"

#include <cmath>
#include <map>
#include <string>

#include "engine/fusion/pose_fusion.h"

namespace skinmap {

namespace {

nlohmann::json fusion_json(const FusionResult& fusion) {
  nlohmann::json frames = nlohmann::json::array();
  std::map<std::string, int> outcomes;
  double solve = 0.0;
  int solved = 0;
  for (std::size_t i = 0; i < fusion.frames.size(); ++i) {
    const FusedFrame& f = fusion.frames[i];
    ++outcomes[to_string(f.outcome)];
    if (f.outcome == FusionOutcome::kUntracked || f.outcome == FusionOutcome::kNoPrevious) continue;
    solve += f.seconds;
    ++solved;
    frames.push_back({{"index", i},
                      {"outcome", to_string(f.outcome)},
                      {"camera_rms_px", f.camera_rms_px},
                      {"fused_rms_px", f.fused_rms_px},
                      {"camera_us_grey", f.camera_us_grey},
                      {"fused_us_grey", f.fused_us_grey},
                      {"sigma_moved", std::isfinite(f.sigma_moved) ? nlohmann::json(f.sigma_moved) : nlohmann::json()}});
  }
  return {{"enabled", true},
          {"skipped", fusion.skipped},
          {"fused", fusion.fused},
          {"kept_camera_only", fusion.kept},
          {"outcomes", outcomes},
          {"prior_translation_mm", fusion.prior_translation_mm},
          {"prior_rotation_deg", fusion.prior_rotation_deg},
          {"prior_measured", fusion.measured_prior},
          {"ultrasound_grey", fusion.ultrasound_grey},
          {"ultrasound_measured", fusion.measured_ultrasound},
          {"seconds", fusion.seconds},
          {"solve_ms_per_frame", solved > 0 ? 1000.0 * solve / solved : 0.0},
          {"frames", frames},
          {"meaning",
           "Bayesian pose fusion (thesis 2.3): per frame the outcome, the reprojection RMS (ideal px) and the mean "
           "absolute ultrasound difference with the previous image (grey levels) at the camera-only and the used pose, "
           "and how far the fused pose lay from the camera-only one in sigma of the camera covariance"}};
}

}  // namespace

PosesFile slam_poses(const SlamResult& slam, const Session& session) {
  PosesFile poses;
  poses.scale = slam.metric ? PoseScale::kMetric : PoseScale::kArbitrary;
  const Rigid3 image_to_camera = camera_from_image(session);
  for (std::size_t i = 0; i < slam.frames.size(); ++i) {
    FramePose pose;
    pose.index = i;
    pose.t = session.frames[i].t;
    pose.tracked = slam.frames[i].tracked;
    if (pose.tracked) {
      pose.world_from_camera = slam.frames[i].camera_from_world.inverse();
      pose.world_from_image = *pose.world_from_camera * image_to_camera;
    }
    poses.frames.push_back(std::move(pose));
  }
  return poses;
}

Report slam_report(const SlamResult& slam, const FusionResult* fusion) {
  Report report;
  report.method = "slam";
  report.scale = slam.metric ? "metric" : "arbitrary";
  if (slam.marker) report.marker_fit_residual_mm = slam.marker->triangulation_residual;
  nlohmann::json sigma = nlohmann::json::array();
  for (std::size_t i = 0; i < slam.frames.size(); ++i) {
    const SlamFrame& f = slam.frames[i];
    report.frames.push_back({i, f.tracked, f.matches, f.inliers,
                             f.matches > 0 ? static_cast<double>(f.inliers) / f.matches : 0.0, f.rms_px, f.keyframe});
    if (f.tracked && f.covariance) {
      // The camera centre's uncertainty: c = -R^T t, so its covariance is R^T S_t R to first
      // order when the rotation is well determined (it is, to < 0.1 deg, on skin).
      const Eigen::Matrix3d R = f.camera_from_world.rotation_matrix();
      const Eigen::Matrix3d centre = R.transpose() * f.covariance->block<3, 3>(3, 3) * R;
      sigma.push_back({{"index", i},
                       {"translation_mm", std::sqrt(centre.trace())},
                       {"rotation_deg", std::sqrt(f.covariance->block<3, 3>(0, 0).trace()) * 180.0 / M_PI},
                       {"relocalized", f.relocalized}});
      if (fusion) sigma.back()["fused"] = fusion->frames[i].outcome == FusionOutcome::kFused;
    }
  }
  const SlamStageTimes& t = slam.times;
  report.stages = {{"decoding", t.decode},
                   {"features and marker detection", t.features},
                   {"initialization", t.initialization},
                   {"tracking", t.tracking},
                   {"mapping (keyframes, local bundle adjustment)", t.mapping},
                   {"loop closure", t.loop_closure},
                   {"global bundle adjustment", t.global_adjustment},
                   {"final pose refinement", t.final_refinement},
                   {"scale", t.scale},
                   {"probe contact adjustment", t.contact_adjustment}};
  if (fusion) report.stages.push_back({"pose fusion", fusion->seconds});
  report.extra["reprojection_error_meaning"] = "slam: RMS reprojection error of the frame's inlier map points, ideal pixels";
  report.extra["keyframe_meaning"] = "slam: the frame is a keyframe of the skin map";
  report.extra["pose_uncertainty"] = sigma;
  report.extra["pose_uncertainty_meaning"] =
      fusion ? "1-sigma of the camera centre (mm, or map units without a marker) and rotation (deg): for a fused frame "
               "(fused: true) the covariance of the fusion's solve (every term whitened by its spread), otherwise the "
               "final SLAM refinement's, scaled by the frame's reprojection variance"
             : "1-sigma of the camera centre (mm, or map units without a marker) and rotation (deg) from the final "
               "refinement's covariance, scaled by the frame's reprojection variance";
  report.extra["fusion"] = fusion ? fusion_json(*fusion) : nlohmann::json{{"enabled", false}};
  nlohmann::json map = {{"keyframes", slam.map.keyframe_count()},
                        {"points", slam.map.valid_point_count()},
                        {"bytes", slam.map_bytes},
                        {"bytes_per_1000_points",
                         slam.map.valid_point_count() > 0
                             ? 1000.0 * static_cast<double>(slam.map_bytes) / static_cast<double>(slam.map.valid_point_count())
                             : 0.0}};
  report.extra["map"] = map;
  if (slam.initialization) {
    const MapInitialization& init = *slam.initialization;
    report.extra["initialization"] = {{"first_frame", init.first},       {"second_frame", init.second},
                                      {"matches", init.matches},         {"inliers", init.inliers},
                                      {"points", init.points},           {"median_parallax_deg", init.median_parallax_deg}};
  }
  nlohmann::json loops = nlohmann::json::array();
  for (const LoopClosureEvent& e : slam.loops) {
    loops.push_back({{"keyframe", e.keyframe},
                     {"old_keyframe", e.old_keyframe},
                     {"retrieved", e.retrieved},
                     {"inliers", e.inliers},
                     {"correction_mm", e.correction_mm},
                     {"correction_deg", e.correction_deg},
                     {"merged_points", e.merged_points},
                     {"linked_observations", e.linked_observations}});
  }
  report.extra["loop_closures"] = loops;
  const ContactAdjustment& contact = slam.contact;
  report.extra["probe_contact"] = {
      {"applied", contact.applied},
      {"skipped", contact.skipped},
      {"sites", contact.sites},
      {"depth_mm", contact.depth_mm},
      {"spread_before_mm", contact.spread_before_mm},
      {"spread_after_mm", contact.spread_after_mm},
      {"rescale", contact.rescale},
      {"meaning",
       "a last global adjustment holding the transducer face (the ultrasound image's top centre) on the mapped skin at "
       "the keyframes (sites) where it lay over it: the face's estimated mean depth in the skin, the RMS of the sites' "
       "depths about it before and after, and the marker's scale refitted afterwards"}};
  report.extra["final_bundle_adjustment"] = {{"residuals", slam.final_bundle.residuals},
                                             {"initial_rms_px", slam.final_bundle.initial_rms_px},
                                             {"final_rms_px", slam.final_bundle.final_rms_px}};
  report.extra["marker"] = {{"sightings", slam.marker_sightings}};
  if (slam.marker) {
    report.extra["marker"]["views"] = slam.marker->views;
    report.extra["marker"]["side_mm"] = slam.marker->side;
    report.extra["marker"]["scale_applied"] = slam.scale_applied;
    report.extra["marker"]["reprojection_rms_px"] = slam.marker->reprojection_rms_px;
    report.extra["marker"]["max_parallax_deg"] = slam.marker->max_parallax_deg;
    report.extra["marker"]["side_relative_error"] = slam.marker->side_relative_error;
    report.extra["marker"]["on_skin_plane"] = slam.marker->on_skin_plane;
    report.extra["marker"]["camera_distance_mm"] = slam.marker->mean_depth;
    if (slam.marker_free) {
      report.extra["marker"]["free_fit"] = {{"side_mm", slam.marker_free->side},
                                            {"reprojection_rms_px", slam.marker_free->reprojection_rms_px},
                                            {"side_relative_error", slam.marker_free->side_relative_error},
                                            {"views", slam.marker_free->views}};
    }
  } else if (!slam.marker_refusal.empty()) {
    report.extra["marker"]["refused"] = slam.marker_refusal;
  }
  return report;
}

}  // namespace skinmap

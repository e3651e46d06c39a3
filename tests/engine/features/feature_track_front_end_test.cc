#include "engine/features/feature_track_front_end.h"

#include <gtest/gtest.h>

#include <map>

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap {
namespace {

// A skin-like texture larger than the view, so the camera can move over it.
cv::Mat texture(int seed) {
  cv::Mat noise(1000, 1400, CV_32F);
  cv::RNG(seed).fill(noise, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(noise, noise, {0, 0}, 3);
  cv::Mat grey;
  noise.convertTo(grey, CV_8U, 300, 128);
  return grey;
}

// The view when texture point b appears at pixel M * b.
cv::Mat view(const cv::Mat& base, const cv::Matx23d& M) {
  cv::Mat frame, bgr;
  cv::warpAffine(base, frame, M, cv::Size(640, 480), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

// Translation by (tx, ty) after a rotation by `deg` about the image centre.
cv::Matx23d motion(double tx, double ty, double deg) {
  const cv::Mat R = cv::getRotationMatrix2D(cv::Point2f(320, 240), deg, 1.0);
  cv::Matx23d M(R);
  M(0, 2) += tx - 300;  // the view starts inside the texture
  M(1, 2) += ty - 250;
  return M;
}

cv::Point2d apply(const cv::Matx23d& M, const cv::Point2d& p) {
  return {M(0, 0) * p.x + M(0, 1) * p.y + M(0, 2), M(1, 0) * p.x + M(1, 1) * p.y + M(1, 2)};
}

cv::Matx23d invert(const cv::Matx23d& M) {
  cv::Matx23d inverse;
  cv::invertAffineTransform(M, inverse);
  return inverse;
}

CameraModel camera() { return CameraModel::from_k({617, 0, 320, 0, 617, 240, 0, 0, 1}, {0, 0, 0, 0, 0}, 640, 480); }

// Distance of every track of `later` from where the true motion takes its position in
// `first` (tracks of `later` not in `first` are skipped).
std::vector<double> track_errors(const TrackedFeatures& first, const cv::Matx23d& M_first, const TrackedFeatures& later,
                                 const cv::Matx23d& M_later) {
  std::map<std::int64_t, cv::Point2d> start;
  for (std::size_t i = 0; i < first.track_ids.size(); ++i) start[first.track_ids[i]] = first.features.keypoints[i].pt;
  const cv::Matx23d texture_from_first = invert(M_first);
  std::vector<double> errors;
  for (std::size_t i = 0; i < later.track_ids.size(); ++i) {
    const auto it = start.find(later.track_ids[i]);
    if (it == start.end()) continue;
    const cv::Point2d truth = apply(M_later, apply(texture_from_first, it->second));
    errors.push_back(cv::norm(truth - cv::Point2d(later.features.keypoints[i].pt)));
  }
  return errors;
}

TEST(FeatureTrackFrontEnd, TracksFollowAKnownMotionToSubPixelAccuracy) {
  const cv::Mat base = texture(1);
  FeatureTrackFrontEnd front_end(FeatureOptions{}, FeatureTrackOptions{}, camera());
  const cv::Matx23d M0 = motion(0, 0, 0);
  const TrackedFeatures first = front_end.next(view(base, M0));
  ASSERT_TRUE(first.keyframe);
  ASSERT_GT(first.track_ids.size(), 300u);
  TrackedFeatures last;
  cv::Matx23d M;
  // 5.3 px and 0.4 degrees a frame: a sweep at 5 mm/s seen at 30 fps.
  for (int k = 1; k <= 5; ++k) {
    M = motion(5.3 * k, -2.1 * k, 0.4 * k);
    last = front_end.next(view(base, M));
    EXPECT_FALSE(last.keyframe) << "frame " << k;
    EXPECT_EQ(last.features.descriptors.rows, static_cast<int>(last.track_ids.size()));
    EXPECT_EQ(last.features.undistorted.size(), last.track_ids.size());
  }
  const std::vector<double> errors = track_errors(first, M0, last, M);
  ASSERT_GT(errors.size(), first.track_ids.size() * 8 / 10);
  double sum = 0.0, worst = 0.0;
  for (double e : errors) {
    sum += e;
    worst = std::max(worst, e);
  }
  std::printf("[ measure ] %zu of %zu tracks after 5 frames; error mean %.3f px, worst %.3f px\n", errors.size(),
              first.track_ids.size(), sum / errors.size(), worst);
  EXPECT_LT(sum / errors.size(), 0.15);
  EXPECT_LT(worst, 1.0);
}

// A patch of other skin slides over the view (a hair, a fold): the flow of the points
// it hides converges somewhere, and only the way back shows that it is wrong.
TEST(FeatureTrackFrontEnd, ForwardBackwardCheckDropsOccludedPoints) {
  const cv::Mat base = texture(2), other = texture(3);
  const cv::Rect occluder(250, 150, 160, 160);
  const cv::Matx23d M0 = motion(0, 0, 0), M1 = motion(4.0, 3.0, 0.0);
  cv::Mat occluded = view(base, M1);
  view(other, M1)(occluder).copyTo(occluded(occluder));
  std::size_t wrong_with_check = 0, wrong_without_check = 0, kept_with_check = 0;
  for (const bool check : {true, false}) {
    FeatureTrackOptions options;
    if (!check) options.max_forward_backward_px = 1e6;
    FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
    const TrackedFeatures first = front_end.next(view(base, M0));
    const TrackedFeatures second = front_end.next(occluded);
    std::size_t wrong = 0;
    for (const double e : track_errors(first, M0, second, M1)) wrong += e > 1.0 ? 1 : 0;
    (check ? wrong_with_check : wrong_without_check) = wrong;
    if (check) kept_with_check = static_cast<std::size_t>(second.carried);
  }
  std::printf("[ measure ] tracks more than 1 px off: %zu with the check (%zu kept), %zu without\n", wrong_with_check,
              kept_with_check, wrong_without_check);
  EXPECT_GT(wrong_without_check, 30u);
  EXPECT_LT(wrong_with_check * 5, wrong_without_check);
  EXPECT_GT(kept_with_check, 300u);
}

TEST(FeatureTrackFrontEnd, GlareDropsThePointsItCovers) {
  const cv::Mat base = texture(4);
  const cv::Matx23d M0 = motion(0, 0, 0), M1 = motion(3.0, -2.0, 0.0);
  cv::Mat glare = view(base, M1);
  const cv::Point centre(400, 260);
  const int radius = 60;
  cv::circle(glare, centre, radius, cv::Scalar(255, 255, 255), cv::FILLED);
  FeatureTrackFrontEnd front_end(FeatureOptions{}, FeatureTrackOptions{}, camera());
  const TrackedFeatures first = front_end.next(view(base, M0));
  const TrackedFeatures second = front_end.next(glare);
  int under_glare_before = 0;
  for (const auto& k : first.features.keypoints) {
    under_glare_before += cv::norm(apply(M1, apply(invert(M0), k.pt)) - cv::Point2d(centre)) < radius - 3 ? 1 : 0;
  }
  ASSERT_GT(under_glare_before, 10);
  for (std::size_t i = 0; i < static_cast<std::size_t>(second.carried); ++i) {
    EXPECT_GE(cv::norm(cv::Point2d(second.features.keypoints[i].pt) - cv::Point2d(centre)), radius - 3.0);
  }
  // Points on the rim, half covered, may still be followed both ways, a little off.
  const std::vector<double> errors = track_errors(first, M0, second, M1);
  std::size_t off = 0;
  for (const double e : errors) off += e > 1.0 ? 1 : 0;
  std::printf("[ measure ] %d points under the glare before; %zu of %zu kept tracks more than 1 px off\n",
              under_glare_before, off, errors.size());
  EXPECT_LT(off * 50, errors.size());
}

TEST(FeatureTrackFrontEnd, KeyframeRefreshesTheTracksWhenTheyThin) {
  const cv::Mat base = texture(5);
  FeatureTrackOptions options;
  options.keyframe_interval = 1000;  // only thinning can trigger a keyframe
  FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
  std::size_t first_count = 0;
  int refreshed_at = -1, born = 0;
  for (int k = 0; k < 30 && refreshed_at < 0; ++k) {
    // 12 px a frame to the left: the left part of the view leaves, new skin enters.
    const TrackedFeatures f = front_end.next(view(base, motion(-12.0 * k, 0, 0)));
    if (k == 0) {
      first_count = f.track_ids.size();
      continue;
    }
    if (f.keyframe) {
      refreshed_at = k;
      born = f.born;
      // The new SIFT points fill the strip the old tracks left.
      int right_strip = 0;
      for (std::size_t i = static_cast<std::size_t>(f.carried); i < f.track_ids.size(); ++i) {
        right_strip += f.features.keypoints[i].pt.x > 640 - 12.0 * k ? 1 : 0;
      }
      EXPECT_GT(right_strip, born / 2);
    } else {
      EXPECT_GE(f.carried, static_cast<int>(options.min_track_fraction * first_count));
    }
  }
  std::printf("[ measure ] keyframe at frame %d, %d tracks born (first keyframe %zu)\n", refreshed_at, born, first_count);
  ASSERT_GT(refreshed_at, 3);  // not at once: the tracks were still fine
  EXPECT_LT(refreshed_at, 25);
  EXPECT_GT(born, 50);
}

// Mean distance of the last frame's tracks from where the true motion takes them from
// the frame each was born in.
double drift_since_birth(const std::vector<TrackedFeatures>& frames, const std::vector<cv::Matx23d>& motions) {
  std::map<std::int64_t, std::pair<std::size_t, cv::Point2d>> birth;
  for (std::size_t f = 0; f < frames.size(); ++f)
    for (std::size_t i = 0; i < frames[f].track_ids.size(); ++i)
      birth.emplace(frames[f].track_ids[i], std::make_pair(f, cv::Point2d(frames[f].features.keypoints[i].pt)));
  const TrackedFeatures& last = frames.back();
  double sum = 0.0;
  for (std::size_t i = 0; i < last.track_ids.size(); ++i) {
    const auto& [f, p] = birth.at(last.track_ids[i]);
    const cv::Point2d truth = apply(motions.back(), apply(invert(motions[f]), p));
    sum += cv::norm(truth - cv::Point2d(last.features.keypoints[i].pt));
  }
  return sum / static_cast<double>(last.track_ids.size());
}

TEST(FeatureTrackFrontEnd, KeyframesSearchOnlyWhereTracksAreMissingYetKeepTheTracksAndTheirAccuracy) {
  const cv::Mat base = texture(8);
  constexpr double kStepPx = 12.0;  // to the left: new skin enters on the right
  std::size_t tracks[2] = {0, 0};
  double drift[2] = {0.0, 0.0};
  for (const bool uncovered_only : {true, false}) {
    FeatureTrackOptions options;
    options.keyframe_interval = 5;
    options.keyframe_uncovered_only = uncovered_only;
    FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
    std::vector<TrackedFeatures> frames;
    std::vector<cv::Matx23d> motions;
    int later_keyframes = 0, born_on_new_skin = 0, born = 0;
    double area = 0.0;
    for (int k = 0; k <= 16; ++k) {
      motions.push_back(motion(-kStepPx * k, 0.5 * k, 0.0));
      frames.push_back(front_end.next(view(base, motions.back())));
      const TrackedFeatures& f = frames.back();
      if (k == 0 || !f.keyframe) continue;
      ++later_keyframes;
      area += f.sift_area;
      born += f.born;
      for (std::size_t i = static_cast<std::size_t>(f.carried); i < f.track_ids.size(); ++i)
        born_on_new_skin += f.features.keypoints[i].pt.x > 640 - kStepPx * options.keyframe_interval - 64 ? 1 : 0;
    }
    ASSERT_GE(later_keyframes, 3);
    const int u = uncovered_only ? 0 : 1;
    tracks[u] = frames.back().track_ids.size();
    drift[u] = drift_since_birth(frames, motions);
    std::printf("[ measure ] %s: %d later keyframes searched %.2f of the image on average, %d of %d new tracks on the "
                "new skin; %zu tracks at the end, %.3f px from the truth since birth\n",
                uncovered_only ? "uncovered only" : "whole image", later_keyframes, area / later_keyframes,
                born_on_new_skin, born, tracks[u], drift[u]);
    if (uncovered_only) {
      EXPECT_LT(area / later_keyframes, 0.3);
      EXPECT_GT(born_on_new_skin, born * 9 / 10);
    } else {
      EXPECT_DOUBLE_EQ(area / later_keyframes, 1.0);
    }
  }
  EXPECT_GT(tracks[0], tracks[1] * 9 / 10);
  EXPECT_LT(drift[0], 0.15);
  EXPECT_LT(drift[0], drift[1] * 1.2 + 0.01);
}

TEST(FeatureTrackFrontEnd, AKeyframeDescribesOnlyThePointsItKeeps) {
  const cv::Mat base = texture(9);
  FeatureTrackOptions options;
  options.max_tracks = 300;
  FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
  const TrackedFeatures first = front_end.next(view(base, motion(0, 0, 0)));
  std::printf("[ measure ] first keyframe: %d SIFT points found, %d described, %zu tracks\n", first.detected,
              first.described, first.track_ids.size());
  ASSERT_GT(first.detected, 3 * options.max_tracks);  // enough that describing all would be waste
  EXPECT_EQ(first.described, static_cast<int>(first.track_ids.size()));
  EXPECT_EQ(first.described, options.max_tracks);
  EXPECT_EQ(first.features.descriptors.rows, options.max_tracks);
  // Chosen strongest first (every cell is empty on the first frame).
  for (std::size_t i = 1; i < first.features.size(); ++i)
    EXPECT_GE(first.features.keypoints[i - 1].response, first.features.keypoints[i].response);
}

TEST(FeatureTrackFrontEnd, CappedKeyframesDescribeAtMostTheCapAndTrackAsAccuratelyAsUncapped) {
  const cv::Mat base = texture(10);
  constexpr double kStepPx = 12.0;  // to the left: new skin enters on the right
  constexpr int kCap = 50;
  double drift[2] = {0.0, 0.0};
  std::size_t tracks[2] = {0, 0};
  for (const bool capped : {true, false}) {
    FeatureTrackOptions options;
    options.keyframe_interval = 4;
    options.keyframe_max_new_points = capped ? kCap : 0;
    FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
    std::vector<TrackedFeatures> frames;
    std::vector<cv::Matx23d> motions;
    int later_keyframes = 0, most_described = 0, detected = 0;
    for (int k = 0; k <= 16; ++k) {
      motions.push_back(motion(-kStepPx * k, 0.4 * k, 0.1 * k));
      frames.push_back(front_end.next(view(base, motions.back())));
      const TrackedFeatures& f = frames.back();
      if (k == 0 || !f.keyframe) continue;
      ++later_keyframes;
      most_described = std::max(most_described, f.described);
      detected += f.detected;
      EXPECT_EQ(f.described, f.born) << "frame " << k;  // nothing described is thrown away
      EXPECT_EQ(f.relinked, 0) << "frame " << k;        // the tracks were never lost
    }
    ASSERT_GE(later_keyframes, 3);
    const int u = capped ? 0 : 1;
    drift[u] = drift_since_birth(frames, motions);
    tracks[u] = frames.back().track_ids.size();
    std::printf("[ measure ] %s: %d later keyframes found %d SIFT points, described at most %d each; %zu tracks at the "
                "end, %.3f px from the truth since birth\n",
                capped ? "capped" : "uncapped", later_keyframes, detected, most_described, tracks[u], drift[u]);
    if (capped) EXPECT_LE(most_described, kCap);
    else EXPECT_GT(most_described, kCap);
  }
  EXPECT_LT(drift[0], 0.15);
  EXPECT_LT(std::abs(drift[0] - drift[1]), 0.02);
  EXPECT_GT(tracks[0], tracks[1] * 8 / 10);
}

TEST(FeatureTrackFrontEnd, DescribingInTheDetectionPassGivesTheTracksDescribingOnlyTheKeptGives) {
  const cv::Mat base = texture(11);
  std::vector<TrackedFeatures> runs[2];
  for (const bool one_pass : {true, false}) {
    FeatureTrackOptions options;
    options.keyframe_interval = 3;
    options.describe_separately_above = one_pass ? 1e9 : 0.0;
    FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
    for (int k = 0; k <= 9; ++k) runs[one_pass ? 0 : 1].push_back(front_end.next(view(base, motion(-9.0 * k, 1.0 * k, 0))));
  }
  int keyframes = 0;
  for (std::size_t f = 0; f < runs[0].size(); ++f) {
    const TrackedFeatures &a = runs[0][f], &b = runs[1][f];
    ASSERT_EQ(a.track_ids, b.track_ids) << "frame " << f;
    for (std::size_t i = 0; i < a.track_ids.size(); ++i) ASSERT_EQ(a.features.keypoints[i].pt, b.features.keypoints[i].pt);
    // The same descriptors but where a crop held no point of SIFT's upsampled octave
    // to start the separate description's pyramid from: then close, not equal.
    std::size_t equal = 0;
    for (int r = 0; r < a.features.descriptors.rows; ++r) {
      const double d = cv::norm(a.features.descriptors.row(r), b.features.descriptors.row(r));
      equal += d == 0.0 ? 1 : 0;
      ASSERT_LT(d, 0.1 * cv::norm(a.features.descriptors.row(r))) << "frame " << f << " row " << r;
    }
    EXPECT_GE(equal, a.track_ids.size() * 95 / 100) << "frame " << f;
    if (f == 0 || !a.keyframe) continue;
    ++keyframes;
    EXPECT_EQ(a.described, a.detected) << "frame " << f;  // one pass describes all it finds
    EXPECT_EQ(b.described, b.born) << "frame " << f;      // the other only what it keeps
  }
  EXPECT_GE(keyframes, 2);
}

TEST(FeatureTrackFrontEnd, ARelinkDescribesOnlyItsStrongestCandidatesYetRelinksTheJump) {
  const cv::Mat base = texture(7);
  FeatureTrackOptions options;
  options.relink_max_candidates = 1500;
  options.recentre_on_loss = false;  // the re-link is what is under test
  FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
  const cv::Matx23d M0 = motion(0, 0, 0), M1 = motion(-180.0, 0, 0);
  const TrackedFeatures first = front_end.next(view(base, M0));
  const TrackedFeatures second = front_end.next(view(base, M1));
  std::printf("[ measure ] jump: %d SIFT points found, %d described, %d relinked\n", second.detected, second.described,
              second.relinked);
  ASSERT_TRUE(second.keyframe);
  ASSERT_GT(second.detected, options.relink_max_candidates);
  EXPECT_EQ(second.described, options.relink_max_candidates);
  EXPECT_GT(second.relinked, 100);
  std::size_t close = 0;
  const std::vector<double> errors = track_errors(first, M0, second, M1);
  for (double e : errors) close += e < 1.5 ? 1 : 0;
  EXPECT_GT(close, errors.size() * 85 / 100);
}

TEST(FeatureTrackFrontEnd, NoMotionKeepsEveryTrackAndKeyframesOnlyOnInterval) {
  const cv::Mat base = texture(6);
  FeatureTrackOptions options;
  options.keyframe_interval = 4;
  FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
  const cv::Mat frame = view(base, motion(0, 0, 0));
  const std::size_t count = front_end.next(frame).track_ids.size();
  for (int k = 1; k <= 8; ++k) {
    const TrackedFeatures f = front_end.next(frame);
    EXPECT_EQ(f.keyframe, k % 4 == 0) << "frame " << k;
    // A few SIFT points on flat texture have too weak a gradient for the flow.
    EXPECT_GE(f.carried, static_cast<int>(count * 99 / 100));
    EXPECT_LE(f.born, static_cast<int>(count / 100));  // SIFT finds the points the tracks already hold
  }
}

TEST(FeatureTrackFrontEnd, AJumpTheFlowCannotFollowIsRecentredByPhaseCorrelation) {
  const cv::Mat base = texture(7);
  FeatureTrackFrontEnd front_end(FeatureOptions{}, FeatureTrackOptions{}, camera());
  const cv::Matx23d M0 = motion(0, 0, 0), M1 = motion(-180.0, 0, 0);
  const TrackedFeatures first = front_end.next(view(base, M0));
  const TrackedFeatures second = front_end.next(view(base, M1));
  std::printf("[ measure ] 180 px jump: recentred by %.1f px, %d of %zu tracks carried, %d re-linked\n",
              second.recentred_px, second.carried, first.track_ids.size(), second.relinked);
  EXPECT_NEAR(second.recentred_px, 180.0, 2.0);
  EXPECT_EQ(second.relinked, 0);
  // The points still in view after the jump (it moved ~28% of the width out) follow it.
  EXPECT_GT(second.carried, static_cast<int>(first.track_ids.size() / 2));
  const std::vector<double> errors = track_errors(first, M0, second, M1);
  std::size_t close = 0;
  for (double e : errors) close += e < 0.5 ? 1 : 0;
  EXPECT_GT(close, errors.size() * 95 / 100);
}

TEST(FeatureTrackFrontEnd, AJumpTheFlowCannotFollowIsRelinkedByDescriptor) {
  const cv::Mat base = texture(7);
  FeatureTrackOptions options;
  options.recentre_on_loss = false;  // the re-link is what is under test
  FeatureTrackFrontEnd front_end(FeatureOptions{}, options, camera());
  const cv::Matx23d M0 = motion(0, 0, 0), M1 = motion(-180.0, 0, 0);
  const TrackedFeatures first = front_end.next(view(base, M0));
  const TrackedFeatures second = front_end.next(view(base, M1));
  EXPECT_TRUE(second.keyframe);
  EXPECT_GT(second.relinked, 100);
  const std::vector<double> errors = track_errors(first, M0, second, M1);
  ASSERT_GE(errors.size(), static_cast<std::size_t>(second.relinked));
  std::size_t close = 0;
  for (double e : errors) close += e < 1.5 ? 1 : 0;
  EXPECT_GT(close, errors.size() * 85 / 100);  // the rest is for RANSAC
  // Consumers join the frames by id.
  EXPECT_EQ(match_track_ids(first.track_ids, second.track_ids).size(), errors.size());
}

TEST(FeatureTrackFrontEnd, BadOptionsAndFramesAreRefusedByName) {
  FeatureTrackOptions options;
  options.window_px = 20;
  EXPECT_NE(options.check().find("window_px"), std::string::npos);
  options = {};
  options.flow_highpass_px = 4;
  EXPECT_NE(options.check().find("flow_highpass_px"), std::string::npos);
  options = {};
  options.relink.ratio = 2.0;
  EXPECT_NE(options.check().find("relink.ratio"), std::string::npos);
  options = {};
  options.uncovered.cell_px = 0;
  EXPECT_NE(options.check().find("uncovered.cell_px"), std::string::npos);
  options = {};
  options.keyframe_max_new_points = -1;
  EXPECT_NE(options.check().find("keyframe_max_new_points"), std::string::npos);
  options = {};
  options.relink_max_candidates = -5;
  EXPECT_NE(options.check().find("relink_max_candidates"), std::string::npos);
  options = {};
  options.min_recentre_response = 1.5;
  EXPECT_NE(options.check().find("min_recentre_response"), std::string::npos);
  options = {};
  options.describe_separately_above = -1.0;
  EXPECT_NE(options.check().find("describe_separately_above"), std::string::npos);
  options = {};
  options.uncovered_margin_px = -1;
  EXPECT_NE(options.check().find("uncovered_margin_px"), std::string::npos);
  EXPECT_THROW(FeatureTrackFrontEnd(FeatureOptions{}, options, camera()), Error);
  FeatureTrackFrontEnd front_end(FeatureOptions{}, FeatureTrackOptions{}, camera());
  EXPECT_THROW(front_end.next(cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(0))), Error);
}

}  // namespace
}  // namespace skinmap

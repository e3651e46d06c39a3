#include "engine/features/feature_track_front_end.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <unordered_map>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "engine/core/error.h"
#include "engine/features/region_sift.h"
#include "engine/features/thread_cpu_clock.h"

namespace skinmap {
namespace {

using Clock = ThreadCpuClock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The coarse grid cell of a point, row-major.
std::size_t grid_cell(const cv::Point2f& p, cv::Size image, int cells_x, int cells_y) {
  const int cx = std::clamp(static_cast<int>(p.x * cells_x / image.width), 0, cells_x - 1);
  const int cy = std::clamp(static_cast<int>(p.y * cells_y / image.height), 0, cells_y - 1);
  return static_cast<std::size_t>(cy * cells_x + cx);
}

std::vector<char> occupied_cells(const std::vector<cv::KeyPoint>& points, cv::Size image, int cells_x, int cells_y) {
  std::vector<char> occupied(static_cast<std::size_t>(cells_x * cells_y), 0);
  for (const cv::KeyPoint& k : points) occupied[grid_cell(k.pt, image, cells_x, cells_y)] = 1;
  return occupied;
}

// Fraction of the grid cells that hold at least one point.
double grid_coverage(const std::vector<cv::KeyPoint>& points, cv::Size image, int cells_x, int cells_y) {
  const std::vector<char> occupied = occupied_cells(points, image, cells_x, cells_y);
  return static_cast<double>(std::count(occupied.begin(), occupied.end(), 1)) / static_cast<double>(occupied.size());
}

// Cells of side `radius`: a point is free when no occupied point lies within `radius`.
class Occupancy {
 public:
  Occupancy(cv::Size image, double radius)
      : radius_(radius),
        cell_(std::max(1.0, radius)),
        cols_(static_cast<int>(image.width / cell_) + 1),
        rows_(static_cast<int>(image.height / cell_) + 1),
        cells_(static_cast<std::size_t>(cols_ * rows_)) {}

  bool free(const cv::Point2f& p) const {
    const int cx = cell_x(p), cy = cell_y(p);
    for (int y = std::max(0, cy - 1); y <= std::min(rows_ - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(cols_ - 1, cx + 1); ++x) {
        for (const cv::Point2f& q : cells_[static_cast<std::size_t>(y * cols_ + x)]) {
          if (cv::norm(p - q) < radius_) return false;
        }
      }
    }
    return true;
  }
  void add(const cv::Point2f& p) { cells_[static_cast<std::size_t>(cell_y(p) * cols_ + cell_x(p))].push_back(p); }

 private:
  int cell_x(const cv::Point2f& p) const { return std::clamp(static_cast<int>(p.x / cell_), 0, cols_ - 1); }
  int cell_y(const cv::Point2f& p) const { return std::clamp(static_cast<int>(p.y / cell_), 0, rows_ - 1); }

  double radius_, cell_;
  int cols_, rows_;
  std::vector<std::vector<cv::Point2f>> cells_;
};

// The image minus its box-filtered self, offset to mid-grey: the illumination falloff
// moves with the camera, not the skin, and breaks the flow's constant-brightness model;
// SIFT's difference of Gaussians ignores it already.
cv::Mat flow_image(const cv::Mat& grey, int highpass_px) {
  if (highpass_px == 0) return grey;
  cv::Mat low, high;
  cv::blur(grey, low, cv::Size(highpass_px, highpass_px));
  cv::addWeighted(grey, 1.0, low, -1.0, 128.0, high);
  return high;
}

// The flow image shrunk for phase correlation, as floats.
cv::Mat coarse_for_correlation(const cv::Mat& flow, int shrink) {
  if (flow.empty()) return {};
  cv::Mat small, real;
  cv::resize(flow, small, cv::Size(flow.cols / shrink, flow.rows / shrink), 0, 0, cv::INTER_AREA);
  small.convertTo(real, CV_32F);
  return real;
}

// The whole view's shift from `before` to `after` (full-resolution pixels), by phase
// correlation of the shrunk images under a Hann window (which keeps the images' edges
// from correlating with themselves); nullopt when its peak is too weak to trust.
std::optional<cv::Point2f> global_shift(const cv::Mat& before, const cv::Mat& after, int shrink, double min_response) {
  if (before.empty() || before.size() != after.size()) return std::nullopt;
  cv::Mat window;
  cv::createHanningWindow(window, before.size(), CV_32F);
  double response = 0.0;
  const cv::Point2d shift = cv::phaseCorrelate(before, after, window, &response);
  if (!(response >= min_response)) return std::nullopt;
  return cv::Point2f(static_cast<float>(shift.x * shrink), static_cast<float>(shift.y * shrink));
}

bool inside(const cv::Point2f& p, cv::Size image, int border) {
  return p.x >= border && p.y >= border && p.x <= image.width - 1 - border && p.y <= image.height - 1 - border;
}

// Phase correlation runs on the flow image shrunk this many times (160 x 120 from 640
// x 480): the skin texture that survives is enough to place the peak to a pixel, which
// the flow refines.
constexpr int kCorrelationShrink = 4;

// Fewest tracks two frames share for their median motion to be trusted.
constexpr std::size_t kMinShared = 8;

float median(std::vector<float>& v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Pyramidal Lucas-Kanade between two frames' pyramids with the forward-backward check.
struct FlowTracker {
  const std::vector<cv::Mat>& before;
  const std::vector<cv::Mat>& after;
  const FeatureTrackOptions& options;
  cv::Size image;
  int border;

  // Where each of `from` went (`to`); per point, whether the flow followed it both
  // ways and it stays inside the border.
  // With `shift`, the forward pass starts from each point moved by it instead of from
  // the point itself.
  std::vector<char> track(const std::vector<cv::Point2f>& from, std::vector<cv::Point2f>& to,
                          const cv::Point2f* shift = nullptr) const {
    std::vector<char> ok(from.size(), 0);
    if (from.empty()) {
      to.clear();
      return ok;
    }
    const cv::Size win(options.window_px, options.window_px);
    const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options.max_iterations,
                                options.epsilon_px);
    std::vector<unsigned char> forward_ok, backward_ok;
    std::vector<float> error;
    int forward_flags = 0;
    if (shift) {
      to.resize(from.size());
      for (std::size_t i = 0; i < from.size(); ++i) to[i] = from[i] + *shift;
      forward_flags = cv::OPTFLOW_USE_INITIAL_FLOW;
    }
    cv::calcOpticalFlowPyrLK(before, after, from, to, forward_ok, error, win, options.pyramid_levels, stop,
                             forward_flags);
    // Back only the points the forward pass kept (each point's flow is independent of
    // the others', so the result is the same): after a jump most are lost already.
    std::vector<std::size_t> checked;
    std::vector<cv::Point2f> there, back;
    for (std::size_t i = 0; i < from.size(); ++i) {
      if (!forward_ok[i] || !inside(to[i], image, border)) continue;
      checked.push_back(i);
      there.push_back(to[i]);
      back.push_back(from[i]);  // the start is the best guess of the way back
    }
    if (checked.empty()) return ok;
    cv::calcOpticalFlowPyrLK(after, before, there, back, backward_ok, error, win, options.pyramid_levels, stop,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    for (std::size_t j = 0; j < checked.size(); ++j) {
      ok[checked[j]] = backward_ok[j] && cv::norm(back[j] - from[checked[j]]) <= options.max_forward_backward_px;
    }
    return ok;
  }
};

}  // namespace

std::string FeatureTrackOptions::check() const {
  if (window_px < 5 || window_px > 101 || window_px % 2 == 0) return "window_px must be odd and in [5, 101]";
  if (pyramid_levels < 0 || pyramid_levels > 8) return "pyramid_levels must be in [0, 8]";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  if (!(epsilon_px > 0.0)) return "epsilon_px must be positive";
  if (flow_highpass_px != 0 && (flow_highpass_px < 3 || flow_highpass_px % 2 == 0))
    return "flow_highpass_px must be 0 (off) or odd and at least 3";
  if (!(min_recentre_response >= 0.0 && min_recentre_response <= 1.0)) return "min_recentre_response must be in [0, 1]";
  if (!(max_forward_backward_px > 0.0)) return "max_forward_backward_px must be positive";
  if (keyframe_interval < 1) return "keyframe_interval must be at least 1";
  if (!(min_track_fraction >= 0.0 && min_track_fraction <= 1.0)) return "min_track_fraction must be in [0, 1]";
  if (min_tracks < 4) return "min_tracks must be at least 4";
  if (coverage_grid_x < 1 || coverage_grid_y < 1) return "coverage_grid_x and coverage_grid_y must be positive";
  if (!(min_coverage >= 0.0 && min_coverage <= 1.0)) return "min_coverage must be in [0, 1]";
  if (!(min_track_distance_px >= 0.0)) return "min_track_distance_px must be 0 or positive";
  if (max_tracks < 0) return "max_tracks must be 0 (no limit) or positive";
  if (max_tracks > 0 && max_tracks < min_tracks) return "max_tracks must be 0 or at least min_tracks";
  if (keyframe_max_new_points < 0) return "keyframe_max_new_points must be 0 (no limit) or positive";
  if (relink_max_candidates < 0) return "relink_max_candidates must be 0 (all) or positive";
  if (!(describe_separately_above >= 0.0)) return "describe_separately_above must be 0 or positive";
  if (std::string bad = uncovered.check(); !bad.empty()) return "uncovered." + bad;
  if (uncovered_margin_px < 0 || uncovered_margin_px > 200) return "uncovered_margin_px must be in [0, 200]";
  if (std::string bad = relink.check(); !bad.empty()) return "relink." + bad;
  return {};
}

FeatureTrackFrontEnd::FeatureTrackFrontEnd(FeatureOptions features, FeatureTrackOptions tracking, CameraModel camera)
    : extractor_(std::move(features), std::move(camera)), tracking_(std::move(tracking)) {
  if (const std::string bad = tracking_.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "configure feature tracking", "FeatureTrackOptions", bad);
  }
}

void FeatureTrackFrontEnd::reset() {
  previous_pyramid_.clear();
  previous_flow_input_.release();
  previous_ = TrackedFeatures{};
  has_previous_ = false;
  frames_since_keyframe_ = 0;
  keyframe_tracks_ = 0;
  keyframe_coverage_ = 0.0;
  keyframe_cells_.clear();
  keyframe_positions_.clear();
  keyframe_density_ = -1.0;
}

TrackedFeatures FeatureTrackFrontEnd::next(const cv::Mat& frame) {
  const CameraModel& camera = extractor_.camera();
  if (frame.cols != camera.width() || frame.rows != camera.height()) {
    throw Error(ErrorKind::kInvalidArgument, "track features", "frame",
                "the frame is " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                    " but the camera model is " + std::to_string(camera.width()) + "x" + std::to_string(camera.height()));
  }
  TrackedFeatures out;
  auto start = Clock::now();
  const cv::Mat grey = to_grey(frame, extractor_.options().grey);
  out.grey_ms = ms_since(start);
  start = Clock::now();
  const cv::Mat prepared = enhance_contrast(grey, extractor_.options().clahe);
  out.clahe_ms = ms_since(start);

  start = Clock::now();
  const cv::Size win(tracking_.window_px, tracking_.window_px);
  std::vector<cv::Mat> pyramid;
  const cv::Mat flow_input = flow_image(tracking_.flow_on_clahe ? prepared : grey, tracking_.flow_highpass_px);
  cv::buildOpticalFlowPyramid(flow_input, pyramid, win, tracking_.pyramid_levels);
  const int border = extractor_.options().border_px;
  if (has_previous_ && previous_.features.size() > 0) {
    const FlowTracker flow{previous_pyramid_, pyramid, tracking_, prepared.size(), border};
    std::vector<cv::Point2f> from;
    for (const cv::KeyPoint& k : previous_.features.keypoints) from.push_back(k.pt);
    std::vector<cv::Point2f> to;
    std::vector<char> ok = flow.track(from, to);
    if (tracking_.recentre_on_loss &&
        std::count(ok.begin(), ok.end(), 1) < static_cast<std::ptrdiff_t>(tracking_.min_tracks)) {
      // The view jumped beyond the flow's reach (a fast move, a dropped frame): phase
      // correlation of 160 x 120 images finds the whole view's shift, and the flow
      // started there follows the points still in view; re-linking by descriptors
      // would cost a whole-image SIFT (on simulated light skin ~0.5 s).
      if (const auto shift = global_shift(coarse_for_correlation(previous_flow_input_, kCorrelationShrink),
                                          coarse_for_correlation(flow_input, kCorrelationShrink), kCorrelationShrink,
                                          tracking_.min_recentre_response)) {
        std::vector<cv::Point2f> shifted_to;
        std::vector<char> shifted_ok = flow.track(from, shifted_to, &*shift);
        if (std::count(shifted_ok.begin(), shifted_ok.end(), 1) > std::count(ok.begin(), ok.end(), 1)) {
          ok = std::move(shifted_ok);
          to = std::move(shifted_to);
          out.recentred_px = std::hypot(shift->x, shift->y);
        }
      }
    }
    const FrameFeatures& before = previous_.features;
    std::vector<int> kept;
    for (std::size_t i = 0; i < from.size(); ++i) {
      if (!ok[i]) continue;
      cv::KeyPoint k = before.keypoints[i];
      k.pt = to[i];
      out.features.keypoints.push_back(k);
      out.track_ids.push_back(previous_.track_ids[i]);
      kept.push_back(static_cast<int>(i));
    }
    out.features.descriptors.create(static_cast<int>(kept.size()), before.descriptors.cols, before.descriptors.type());
    for (std::size_t r = 0; r < kept.size(); ++r) before.descriptors.row(kept[r]).copyTo(out.features.descriptors.row(static_cast<int>(r)));
    out.carried = static_cast<int>(kept.size());
  }
  out.flow_ms = ms_since(start);

  ++frames_since_keyframe_;
  const int survivors = out.carried;
  const bool lost = survivors < tracking_.min_tracks;
  const bool need_keyframe =
      !has_previous_ || lost || frames_since_keyframe_ >= tracking_.keyframe_interval ||
      survivors < tracking_.min_track_fraction * keyframe_tracks_ ||
      grid_coverage(out.features.keypoints, prepared.size(), tracking_.coverage_grid_x, tracking_.coverage_grid_y) <
          tracking_.min_coverage * keyframe_coverage_;
  if (need_keyframe) add_keyframe_points(prepared, has_previous_ && lost, out);

  start = Clock::now();
  std::vector<Eigen::Vector2d> pixels;
  pixels.reserve(out.features.size());
  for (const cv::KeyPoint& k : out.features.keypoints) pixels.emplace_back(k.pt.x, k.pt.y);
  out.features.undistorted = extractor_.camera().undistort_pixels(pixels);
  out.association_ms += ms_since(start);

  previous_pyramid_ = std::move(pyramid);
  previous_flow_input_ = flow_input;  // for the next frame's phase correlation, should its flow lose the view
  previous_ = out;
  has_previous_ = true;
  return out;
}

void FeatureTrackFrontEnd::add_keyframe_points(const cv::Mat& prepared, bool relink, TrackedFeatures& out) {
  out.keyframe = true;
  frames_since_keyframe_ = 0;
  const FeatureOptions& features = extractor_.options();
  const cv::Size size = prepared.size();
  auto start = Clock::now();
  std::vector<cv::Rect> regions = {cv::Rect(0, 0, size.width, size.height)};
  if (tracking_.keyframe_uncovered_only && !relink && !out.features.keypoints.empty()) {
    std::vector<cv::Point2f> tracks;
    tracks.reserve(out.features.size());
    for (const cv::KeyPoint& k : out.features.keypoints) tracks.push_back(k.pt);
    regions = search_regions(tracks, out.track_ids, size);
  }
  out.sift_area = area_fraction(regions, size);
  // As many new points as max_tracks and keyframe_max_new_points leave room for.
  std::size_t room = SIZE_MAX;
  if (tracking_.max_tracks > 0) {
    const std::size_t limit = static_cast<std::size_t>(tracking_.max_tracks);
    room = limit > out.track_ids.size() ? limit - out.track_ids.size() : 0;
  }
  // The cap is for keyframes that top up live tracks; a start from nothing fills up.
  if (tracking_.keyframe_max_new_points > 0 && !relink && !out.features.keypoints.empty())
    room = std::min(room, static_cast<std::size_t>(tracking_.keyframe_max_new_points));
  // Describe in the detection's pass unless the last keyframe's density of points
  // predicts that more would go undescribed than a second pyramid costs.
  const double searched_px = out.sift_area * size.area();
  bool one_pass = false;
  if (keyframe_density_ >= 0.0) {
    std::size_t wanted = room;
    if (relink) wanted = tracking_.relink_max_candidates > 0 ? static_cast<std::size_t>(tracking_.relink_max_candidates) : SIZE_MAX;
    const double expected = keyframe_density_ * searched_px;
    const double surplus = expected - std::min(expected, static_cast<double>(wanted));
    one_pass = surplus <= tracking_.describe_separately_above * searched_px / 1e5;
  }
  const RegionKeypoints sift = detect_sift_in_regions(prepared, regions, features.sift, features.border_px,
                                                      tracking_.uncovered_margin_px, one_pass);
  out.detected = static_cast<int>(sift.size());
  if (searched_px > 0.0) keyframe_density_ = static_cast<double>(sift.size()) / searched_px;
  out.sift_ms = ms_since(start);

  // Choose the points to keep before describing any: re-linked ones first (they
  // continue tracks), then new ones where no track is (the skin that came into view),
  // then the rest, each strongest first (the detector's order), none within
  // min_track_distance_px of another track, as many as max_tracks and
  // keyframe_max_new_points leave room for. Only a re-link describes more: the
  // strongest relink_max_candidates, to match them to the lost tracks.
  start = Clock::now();
  std::vector<int> candidates;
  std::vector<std::int64_t> candidate_ids;
  cv::Mat candidate_descriptors;
  const bool relinking = relink && previous_.features.size() > 1 && sift.size() > 0;
  if (relinking) {
    std::size_t n = sift.size();
    if (tracking_.relink_max_candidates > 0) n = std::min(n, static_cast<std::size_t>(tracking_.relink_max_candidates));
    candidates.resize(n);
    for (std::size_t i = 0; i < n; ++i) candidates[i] = static_cast<int>(i);
    const auto describe_start = Clock::now();
    candidate_descriptors = describe_sift_points(prepared, sift, candidates, features.sift);
    out.describe_ms += ms_since(describe_start);
    candidate_ids.assign(n, -1);
    // Ids of tracks the flow still has must not be given twice.
    std::unordered_map<std::int64_t, char> carried;
    for (const std::int64_t id : out.track_ids) carried[id] = 1;
    for (const cv::DMatch& m : match_descriptors(candidate_descriptors, previous_.features.descriptors, tracking_.relink)) {
      const std::int64_t id = previous_.track_ids[static_cast<std::size_t>(m.trainIdx)];
      if (carried.emplace(id, 1).second) candidate_ids[static_cast<std::size_t>(m.queryIdx)] = id;
    }
  } else {
    candidates.resize(sift.size());
    for (std::size_t i = 0; i < sift.size(); ++i) candidates[i] = static_cast<int>(i);
  }
  Occupancy occupied(size, tracking_.min_track_distance_px);
  for (const cv::KeyPoint& k : out.features.keypoints) occupied.add(k.pt);
  const int gx = tracking_.coverage_grid_x, gy = tracking_.coverage_grid_y;
  const std::vector<char> covered = occupied_cells(out.features.keypoints, size, gx, gy);
  std::vector<int> chosen;  // indices into candidates
  for (const int pass : {0, 1, 2}) {
    for (std::size_t c = 0; c < candidates.size() && chosen.size() < room; ++c) {
      const cv::KeyPoint& k = sift.keypoints[static_cast<std::size_t>(candidates[c])];
      const bool in_empty_cell = !covered[grid_cell(k.pt, size, gx, gy)];
      const int wanted = relinking && candidate_ids[c] >= 0 ? 0 : in_empty_cell ? 1 : 2;
      if (wanted != pass || !occupied.free(k.pt)) continue;
      occupied.add(k.pt);
      chosen.push_back(static_cast<int>(c));
    }
  }
  out.association_ms = ms_since(start) - out.describe_ms;

  std::vector<std::int64_t> ids(chosen.size(), -1);
  cv::Mat described(static_cast<int>(chosen.size()), 128, CV_32F);
  if (relinking) {
    for (std::size_t c = 0; c < chosen.size(); ++c) {
      ids[c] = candidate_ids[static_cast<std::size_t>(chosen[c])];
      candidate_descriptors.row(chosen[c]).copyTo(described.row(static_cast<int>(c)));
    }
    out.described = one_pass ? out.detected : static_cast<int>(candidates.size());
  } else {
    const auto describe_start = Clock::now();
    described = describe_sift_points(prepared, sift, chosen, features.sift);
    out.describe_ms = ms_since(describe_start);
    out.described = one_pass ? out.detected : static_cast<int>(chosen.size());
  }
  start = Clock::now();
  cv::Mat descriptors(static_cast<int>(out.track_ids.size() + chosen.size()), described.cols, described.type());
  if (!out.features.descriptors.empty()) out.features.descriptors.copyTo(descriptors.rowRange(0, out.features.descriptors.rows));
  int row = out.features.descriptors.rows;
  for (std::size_t c = 0; c < chosen.size(); ++c) {
    out.features.keypoints.push_back(sift.keypoints[static_cast<std::size_t>(candidates[static_cast<std::size_t>(chosen[c])])]);
    described.row(static_cast<int>(c)).copyTo(descriptors.row(row++));
    if (ids[c] >= 0) {
      out.track_ids.push_back(ids[c]);
      ++out.relinked;
    } else {
      out.track_ids.push_back(next_id_++);
      ++out.born;
    }
  }
  out.features.descriptors = descriptors;
  keyframe_tracks_ = static_cast<int>(out.track_ids.size());
  std::vector<cv::Point2f> positions;
  positions.reserve(out.features.size());
  keyframe_positions_.clear();
  for (std::size_t i = 0; i < out.features.size(); ++i) {
    positions.push_back(out.features.keypoints[i].pt);
    keyframe_positions_.emplace(out.track_ids[i], out.features.keypoints[i].pt);
  }
  keyframe_cells_ = cell_counts(positions, size, tracking_.uncovered);
  keyframe_coverage_ = grid_coverage(out.features.keypoints, size, gx, gy);
  out.association_ms += ms_since(start);
}

std::vector<cv::Rect> FeatureTrackFrontEnd::search_regions(const std::vector<cv::Point2f>& tracks,
                                                           const std::vector<std::int64_t>& ids, cv::Size image) const {
  // The view's motion since the last keyframe: the median displacement of the tracks
  // both hold (robust to the few the flow got wrong).
  std::vector<float> dx, dy;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (const auto it = keyframe_positions_.find(ids[i]); it != keyframe_positions_.end()) {
      dx.push_back(tracks[i].x - it->second.x);
      dy.push_back(tracks[i].y - it->second.y);
    }
  }
  if (dx.size() < kMinShared) return uncovered_regions(tracks, image, tracking_.uncovered);
  return uncovered_regions(tracks, image, keyframe_cells_, cv::Point2f(median(dx), median(dy)), tracking_.uncovered);
}

std::vector<cv::DMatch> match_track_ids(const std::vector<std::int64_t>& from, const std::vector<std::int64_t>& to) {
  std::unordered_map<std::int64_t, int> index;
  index.reserve(to.size());
  for (std::size_t j = 0; j < to.size(); ++j) index.emplace(to[j], static_cast<int>(j));
  std::vector<cv::DMatch> matches;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (const auto it = index.find(from[i]); it != index.end()) matches.emplace_back(static_cast<int>(i), it->second, 0.0f);
  }
  return matches;
}

}  // namespace skinmap

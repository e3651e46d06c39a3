#include "engine/slam/map_descriptor_index.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>

#include <opencv2/flann.hpp>

#include "engine/core/error.h"

namespace skinmap {

std::string RetrievalOptions::check() const {
  if (neighbours < 3) return "neighbours must be at least 3";
  if (!(ratio > 0.0 && ratio <= 1.0)) return "ratio must be in (0, 1]";
  if (!(c1 > 0.0 && c1 <= 1.0)) return "c1 must be in (0, 1]";
  if (!(c2 > 0.0 && c2 <= 1.0)) return "c2 must be in (0, 1]";
  if (!(max_distance > 0.0f)) return "max_distance must be positive";
  if (trees < 1) return "trees must be at least 1";
  if (checks < 1) return "checks must be at least 1";
  if (auto bad = vote.check(); !bad.empty()) return "vote." + bad;
  return {};
}

namespace {

// One 128-float row into the space the index searches (RetrievalOptions::root_sift).
void index_row(const float* in, bool root_sift, float* out) {
  if (!root_sift) {
    std::copy(in, in + 128, out);
    return;
  }
  float l1 = 0.0f;
  for (int i = 0; i < 128; ++i) l1 += std::abs(in[i]);
  const float scale = l1 > 0.0f ? 512.0f * 512.0f / l1 : 0.0f;
  for (int i = 0; i < 128; ++i) out[i] = std::sqrt(std::abs(in[i]) * scale);
}

}  // namespace

// OpenCV's copy of FLANN, not Debian's libflann: libflann 1.9 shuffles the points of
// every randomised tree with std::random_device, so its trees, and with them the
// approximate neighbours, differ from run to run whatever seed_random says; OpenCV's
// draws from cv::theRNG(), which is seeded here for each build.
struct MapDescriptorIndex::Impl {
  RetrievalOptions options;
  cv::Mat rows;                                   // CV_32F, one descriptor per row, in index space
  std::vector<int> point_of_row;
  std::vector<std::vector<int>> rows_of_point;
  std::unique_ptr<cv::flann::Index> index;  // refers to `rows`: reset before they change

  // Rows for exactly `points`, in their order, then a fresh index over them.
  void hold(const SkinMap& map, const std::vector<int>& points) {
    index.reset();
    std::size_t count = 0;
    for (int p : points) count += static_cast<std::size_t>(map.point(p).descriptors.rows);
    rows.create(static_cast<int>(count), 128, CV_32F);
    point_of_row.clear();
    rows_of_point.assign(static_cast<std::size_t>(map.point_count()), {});
    int r = 0;
    for (int p : points) {
      const cv::Mat& d = map.point(p).descriptors;
      for (int k = 0; k < d.rows; ++k, ++r) {
        index_row(d.ptr<float>(k), options.root_sift, rows.ptr<float>(r));
        rows_of_point[static_cast<std::size_t>(p)].push_back(r);
        point_of_row.push_back(p);
      }
    }
    if (rows.empty()) return;
    cv::RNG& rng = cv::theRNG();
    const std::uint64_t saved = rng.state;
    rng.state = 0x5EED;
    index = std::make_unique<cv::flann::Index>(rows, cv::flann::KDTreeIndexParams(options.trees), cvflann::FLANN_DIST_L2);
    rng.state = saved;
  }
};

namespace {

void check_options(const RetrievalOptions& options) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "map descriptor index", "RetrievalOptions", bad);
  }
}

}  // namespace

MapDescriptorIndex::MapDescriptorIndex(const RetrievalOptions& options) : impl_(std::make_unique<Impl>()) {
  check_options(options);
  impl_->options = options;
}

MapDescriptorIndex::MapDescriptorIndex(const SkinMap& map, const RetrievalOptions& options,
                                       const std::function<bool(int point)>& include)
    : impl_(std::make_unique<Impl>()) {
  check_options(options);
  impl_->options = options;
  std::vector<int> points;
  for (int p = 0; p < map.point_count(); ++p) {
    const MapPoint& point = map.point(p);
    if (point.valid && (!include || include(p))) points.push_back(p);
  }
  impl_->hold(map, points);
}

MapDescriptorIndex::~MapDescriptorIndex() = default;

void MapDescriptorIndex::update(const SkinMap& map, const std::vector<char>& wanted) {
  std::vector<int> points;
  bool changed = false;
  for (int p = 0; p < map.point_count(); ++p) {
    const bool want = map.point(p).valid && static_cast<std::size_t>(p) < wanted.size() && wanted[static_cast<std::size_t>(p)];
    if (want) points.push_back(p);
    const bool held = static_cast<std::size_t>(p) < impl_->rows_of_point.size() &&
                      !impl_->rows_of_point[static_cast<std::size_t>(p)].empty();
    changed = changed || want != held;
  }
  // Rebuilt whole (the trees of a few thousand rows take milliseconds), so it holds
  // the same trees as a fresh index over the same points, and their newest descriptors.
  if (changed) impl_->hold(map, points);
}

const RetrievalOptions& MapDescriptorIndex::options() const { return impl_->options; }

std::size_t MapDescriptorIndex::descriptor_count() const { return static_cast<std::size_t>(impl_->rows.rows); }

std::vector<PointMatch> MapDescriptorIndex::retrieve(const FrameFeatures& features) const {
  std::vector<PointMatch> accepted;
  if (!impl_->index || impl_->rows.empty() || features.size() == 0) return accepted;
  const RetrievalOptions& o = impl_->options;
  const int rows = static_cast<int>(features.size());
  const int k = std::min<int>(o.neighbours, impl_->rows.rows);
  cv::Mat queries(rows, 128, CV_32F);
  for (int q = 0; q < rows; ++q) index_row(features.descriptors.ptr<float>(q), o.root_sift, queries.ptr<float>(q));
  cv::Mat index_matrix(rows, k, CV_32S), distance_matrix(rows, k, CV_32F);
  impl_->index->knnSearch(queries, index_matrix, distance_matrix, k, cv::flann::SearchParams(o.checks));
  const int* indices = index_matrix.ptr<int>();
  const float* squared = distance_matrix.ptr<float>();

  std::map<int, PointMatch> best_of_point;
  for (int q = 0; q < rows; ++q) {
    const int* idx = indices + static_cast<std::size_t>(q) * static_cast<std::size_t>(k);
    const float* d2 = squared + static_cast<std::size_t>(q) * static_cast<std::size_t>(k);
    if (idx[0] < 0) continue;
    const int best_point = impl_->point_of_row[static_cast<std::size_t>(idx[0])];
    const float d1 = std::sqrt(d2[0]);
    if (d1 > o.max_distance) continue;
    bool accept = false;
    if (o.criterion == RetrievalCriterion::kThesis) {
      if (k < 3 || idx[2] < 0) continue;
      const float dd2 = std::sqrt(d2[1]), dd3 = std::sqrt(d2[2]);
      accept = d1 > o.c1 * dd2 && dd2 < o.c2 * dd3;
    } else {
      float other = std::numeric_limits<float>::infinity();
      for (int j = 1; j < k; ++j) {
        if (idx[j] < 0) break;
        if (impl_->point_of_row[static_cast<std::size_t>(idx[j])] != best_point) {
          other = std::sqrt(d2[j]);
          break;
        }
      }
      accept = !std::isfinite(other) || d1 < o.ratio * other;
    }
    if (!accept) continue;
    auto [it, inserted] = best_of_point.try_emplace(best_point, PointMatch{best_point, q, d1});
    if (!inserted && d1 < it->second.distance) it->second = PointMatch{best_point, q, d1};
  }
  accepted.reserve(best_of_point.size());
  for (const auto& [p, m] : best_of_point) accepted.push_back(m);
  std::sort(accepted.begin(), accepted.end(), [](const PointMatch& a, const PointMatch& b) { return a.keypoint < b.keypoint; });
  return accepted;
}

}  // namespace skinmap

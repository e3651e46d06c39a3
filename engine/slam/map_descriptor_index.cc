#include "engine/slam/map_descriptor_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <flann/flann.hpp>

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

struct MapDescriptorIndex::Impl {
  RetrievalOptions options;
  // FLANN keeps pointers to the rows, so every block of rows lives as long as the index.
  std::vector<std::unique_ptr<float[]>> blocks;
  std::vector<int> point_of_row;                    // by FLANN row id (ids run in order of adding)
  std::vector<std::vector<std::size_t>> rows_of_point;
  std::size_t active_rows = 0;
  std::unique_ptr<flann::Index<flann::L2<float>>> index;

  void add(const SkinMap& map, const std::vector<int>& points) {
    std::size_t rows = 0;
    for (int p : points) rows += static_cast<std::size_t>(map.point(p).descriptors.rows);
    if (rows == 0) return;
    auto block = std::make_unique<float[]>(rows * 128);
    float* out = block.get();
    if (rows_of_point.size() < static_cast<std::size_t>(map.point_count())) {
      rows_of_point.resize(static_cast<std::size_t>(map.point_count()));
    }
    for (int p : points) {
      const cv::Mat& d = map.point(p).descriptors;
      for (int r = 0; r < d.rows; ++r) {
        index_row(d.ptr<float>(r), options.root_sift, out);
        out += 128;
        rows_of_point[static_cast<std::size_t>(p)].push_back(point_of_row.size());
        point_of_row.push_back(p);
      }
    }
    const flann::Matrix<float> matrix(block.get(), rows, 128);
    flann::seed_random(1);  // FLANN's trees are randomised: fix them so results repeat
    if (!index) {
      index = std::make_unique<flann::Index<flann::L2<float>>>(matrix, flann::KDTreeIndexParams(options.trees));
      index->buildIndex();
    } else {
      index->addPoints(matrix, 2.0f);
    }
    blocks.push_back(std::move(block));
    active_rows += rows;
  }

  void remove(int p) {
    for (std::size_t row : rows_of_point[static_cast<std::size_t>(p)]) index->removePoint(row);
    active_rows -= rows_of_point[static_cast<std::size_t>(p)].size();
    rows_of_point[static_cast<std::size_t>(p)].clear();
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
  impl_->add(map, points);
}

MapDescriptorIndex::~MapDescriptorIndex() = default;

void MapDescriptorIndex::update(const SkinMap& map, const std::vector<char>& wanted) {
  impl_->rows_of_point.resize(std::max(impl_->rows_of_point.size(), static_cast<std::size_t>(map.point_count())));
  std::vector<int> added;
  for (int p = 0; p < map.point_count(); ++p) {
    const bool want = map.point(p).valid && static_cast<std::size_t>(p) < wanted.size() && wanted[static_cast<std::size_t>(p)];
    const bool held = !impl_->rows_of_point[static_cast<std::size_t>(p)].empty();
    if (want && !held) added.push_back(p);
    if (!want && held) impl_->remove(p);
  }
  impl_->add(map, added);
}

std::size_t MapDescriptorIndex::descriptor_count() const { return impl_->active_rows; }

std::vector<PointMatch> MapDescriptorIndex::retrieve(const FrameFeatures& features) const {
  std::vector<PointMatch> accepted;
  if (!impl_->index || impl_->active_rows == 0 || features.size() == 0) return accepted;
  const RetrievalOptions& o = impl_->options;
  const int rows = static_cast<int>(features.size());
  const int k = std::min<int>(o.neighbours, static_cast<int>(impl_->active_rows));
  cv::Mat queries(rows, 128, CV_32F);
  for (int q = 0; q < rows; ++q) index_row(features.descriptors.ptr<float>(q), o.root_sift, queries.ptr<float>(q));
  flann::Matrix<float> query(queries.ptr<float>(), static_cast<std::size_t>(rows), 128);
  std::vector<int> indices(static_cast<std::size_t>(rows * k));
  std::vector<float> squared(static_cast<std::size_t>(rows * k));
  flann::Matrix<int> index_matrix(indices.data(), static_cast<std::size_t>(rows), static_cast<std::size_t>(k));
  flann::Matrix<float> distance_matrix(squared.data(), static_cast<std::size_t>(rows), static_cast<std::size_t>(k));
  flann::SearchParams params(o.checks);
  params.cores = 1;  // deterministic order; callers parallelise over frames
  impl_->index->knnSearch(query, index_matrix, distance_matrix, static_cast<std::size_t>(k), params);

  std::map<int, PointMatch> best_of_point;
  for (int q = 0; q < rows; ++q) {
    const int* idx = &indices[static_cast<std::size_t>(q * k)];
    const float* d2 = &squared[static_cast<std::size_t>(q * k)];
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

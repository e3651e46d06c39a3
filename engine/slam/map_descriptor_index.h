// Approximate nearest-neighbour search over every descriptor of the skin map (FLANN
// randomised k-d trees, seeded: the same map and frame give the same matches on every
// run), for matching a frame with no pose prior: relocalization after tracking loss,
// loop closure, and a later visit (thesis 2.4).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/features/frame_features.h"
#include "engine/slam/covisibility_vote.h"
#include "engine/slam/guided_matching.h"
#include "engine/slam/skin_map.h"

namespace skinmap {

enum class RetrievalCriterion {
  // Thesis (2.18-2.19) on the three nearest descriptors d1 <= d2 <= d3:
  // accept when d1 > c1 d2 (the two nearest agree, as a point's own two descriptors
  // should) and d2 < c2 d3 (they stand out from the rest).
  kThesis,
  // Lowe's ratio between the nearest point and the nearest *other* point, over all
  // of each point's descriptors: the thesis' idea generalised to any number of
  // descriptors per point, and not fooled when both nearest rows are the same point.
  kDistinctPointRatio,
};

struct RetrievalOptions {
  RetrievalCriterion criterion = RetrievalCriterion::kDistinctPointRatio;
  int neighbours = 8;       // rows fetched per query (>= 3)
  double ratio = 0.8;       // kDistinctPointRatio
  double c1 = 0.7, c2 = 0.7;  // kThesis, as in the thesis
  float max_distance = 300.0f;
  // Search in RootSIFT space (Arandjelovic and Zisserman 2012: the Hellinger kernel on
  // L1-normalised SIFT, i.e. Euclidean on its element-wise square roots, scaled here to
  // SIFT's norm of 512 so that distances keep their meaning): a few large histogram
  // bins no longer dominate the distance. false: plain SIFT, as in the thesis.
  bool root_sift = true;
  int trees = 4;
  int checks = 128;         // leaves visited per query: speed against recall
  // Applied by relocalize_frame to what the criterion accepted (covisibility_vote.h).
  CovisibilityVoteOptions vote;

  std::string check() const;
};

class MapDescriptorIndex {
 public:
  // Indexes the descriptors of the valid points for which `include` is true (all when
  // empty). Deterministic for the same map.
  MapDescriptorIndex(const SkinMap& map, const RetrievalOptions& options,
                     const std::function<bool(int point)>& include = {});
  // An index that grows with the map: empty until update() is called.
  explicit MapDescriptorIndex(const RetrievalOptions& options);
  ~MapDescriptorIndex();
  MapDescriptorIndex(const MapDescriptorIndex&) = delete;
  MapDescriptorIndex& operator=(const MapDescriptorIndex&) = delete;

  // Makes the index hold exactly the valid points with `wanted[p]` set, rebuilding it
  // when that set has changed; it then finds what a fresh index over the set finds.
  void update(const SkinMap& map, const std::vector<char>& wanted);

  const RetrievalOptions& options() const;
  std::size_t descriptor_count() const;
  // Correspondences accepted by the criterion, one per keypoint at most and one per point.
  std::vector<PointMatch> retrieve(const FrameFeatures& features) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skinmap

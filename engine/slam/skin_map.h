// The skin map: 3D skin points with the SIFT descriptors of every keyframe that saw
// them (the thesis kept two), and the keyframes with their poses and features.
//
// World frame: the first keyframe's camera frame, in millimetres once the scale marker
// has fixed the scale (otherwise in units of the initial baseline).
// Points are never erased, only invalidated, so indices stay stable for the keyframes'
// keypoint-to-point links and for saved maps.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "engine/features/frame_features.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct MapObservation {
  int keyframe = -1;
  int keypoint = -1;
};

struct MapPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::vector<MapObservation> observations;
  cv::Mat descriptors;  // CV_32F, one 128-row per observation, same order
  bool valid = true;
  int merged_into = -1;  // set when merged into another point (loop closure)
};

struct Keyframe {
  std::size_t frame_index = 0;  // index of the session frame
  Rigid3 camera_from_world;
  FrameFeatures features;
  std::vector<int> point_of_keypoint;  // map point index per keypoint, -1 for none

  int mapped_keypoints() const {
    int n = 0;
    for (int p : point_of_keypoint) n += p >= 0 ? 1 : 0;
    return n;
  }
};

class SkinMap {
 public:
  const std::vector<Keyframe>& keyframes() const { return keyframes_; }
  const std::vector<MapPoint>& points() const { return points_; }
  Keyframe& keyframe(int k) { return keyframes_.at(static_cast<std::size_t>(k)); }
  const Keyframe& keyframe(int k) const { return keyframes_.at(static_cast<std::size_t>(k)); }
  MapPoint& point(int p) { return points_.at(static_cast<std::size_t>(p)); }
  const MapPoint& point(int p) const { return points_.at(static_cast<std::size_t>(p)); }
  int keyframe_count() const { return static_cast<int>(keyframes_.size()); }
  int point_count() const { return static_cast<int>(points_.size()); }
  std::size_t valid_point_count() const;

  int add_keyframe(Keyframe keyframe);
  int add_point(const Eigen::Vector3d& position);
  // Links keypoint `keypoint` of keyframe `k` to point `p` and stores its descriptor.
  // A keypoint already linked, or a keyframe already observing the point, is left alone.
  void add_observation(int p, int k, int keypoint);
  // Drops the point's links; its index stays reserved.
  void invalidate_point(int p);
  // Moves every observation of `from` onto `into` and invalidates `from` (loop closure:
  // two points that are the same skin feature). Keyframes seeing both keep `into`'s.
  void merge_points(int into, int from);
  // `p`, or the point it was (transitively) merged into; -1 when that is invalid.
  int resolve(int p) const;

  // x -> scale * x for points and camera centres (camera_from_world translations scale too).
  void apply_scale(double scale);
  // Replaces the world frame: new_from_old is applied to every point and pose.
  void apply_rigid(const Rigid3& new_from_old);

  // Heap bytes held (descriptors, features, links), for the memory figure per 1000 points.
  std::size_t bytes() const;

 private:
  std::vector<Keyframe> keyframes_;
  std::vector<MapPoint> points_;
};

}  // namespace skinmap

#include "engine/slam/skin_map.h"

#include <algorithm>

#include "engine/core/error.h"

namespace skinmap {

std::size_t SkinMap::valid_point_count() const {
  return static_cast<std::size_t>(
      std::count_if(points_.begin(), points_.end(), [](const MapPoint& p) { return p.valid; }));
}

int SkinMap::add_keyframe(Keyframe keyframe) {
  keyframe.point_of_keypoint.assign(keyframe.features.size(), -1);
  keyframes_.push_back(std::move(keyframe));
  return keyframe_count() - 1;
}

int SkinMap::add_point(const Eigen::Vector3d& position) {
  MapPoint point;
  point.position = position;
  points_.push_back(std::move(point));
  return point_count() - 1;
}

void SkinMap::add_observation(int p, int k, int keypoint) {
  MapPoint& point = this->point(p);
  Keyframe& frame = this->keyframe(k);
  if (keypoint < 0 || keypoint >= static_cast<int>(frame.point_of_keypoint.size())) {
    throw Error(ErrorKind::kInvalidArgument, "skin map", "keypoint " + std::to_string(keypoint),
                "is not a keypoint of keyframe " + std::to_string(k));
  }
  if (frame.point_of_keypoint[static_cast<std::size_t>(keypoint)] >= 0) return;
  for (const MapObservation& o : point.observations) {
    if (o.keyframe == k) return;
  }
  frame.point_of_keypoint[static_cast<std::size_t>(keypoint)] = p;
  point.observations.push_back({k, keypoint});
  point.descriptors.push_back(frame.features.descriptors.row(keypoint));
}

void SkinMap::invalidate_point(int p) {
  MapPoint& point = this->point(p);
  for (const MapObservation& o : point.observations) {
    keyframe(o.keyframe).point_of_keypoint[static_cast<std::size_t>(o.keypoint)] = -1;
  }
  point.observations.clear();
  point.descriptors.release();
  point.valid = false;
}

void SkinMap::merge_points(int into, int from) {
  if (into == from) return;
  const std::vector<MapObservation> moved = point(from).observations;
  invalidate_point(from);
  point(from).merged_into = into;
  for (const MapObservation& o : moved) add_observation(into, o.keyframe, o.keypoint);
}

int SkinMap::resolve(int p) const {
  for (int hops = 0; p >= 0 && hops < point_count(); ++hops) {
    const MapPoint& candidate = point(p);
    if (candidate.valid) return p;
    p = candidate.merged_into;
  }
  return -1;
}

void SkinMap::apply_scale(double scale) {
  for (MapPoint& p : points_) p.position *= scale;
  for (Keyframe& k : keyframes_) k.camera_from_world.translation *= scale;
}

void SkinMap::apply_rigid(const Rigid3& new_from_old) {
  const Rigid3 old_from_new = new_from_old.inverse();
  for (MapPoint& p : points_) p.position = new_from_old * p.position;
  for (Keyframe& k : keyframes_) k.camera_from_world = k.camera_from_world * old_from_new;
}

std::size_t SkinMap::bytes() const {
  std::size_t total = points_.capacity() * sizeof(MapPoint) + keyframes_.capacity() * sizeof(Keyframe);
  for (const MapPoint& p : points_) {
    total += p.observations.capacity() * sizeof(MapObservation) + p.descriptors.total() * p.descriptors.elemSize();
  }
  for (const Keyframe& k : keyframes_) {
    total += k.features.keypoints.capacity() * sizeof(cv::KeyPoint) +
             k.features.undistorted.capacity() * sizeof(Eigen::Vector2d) +
             k.features.descriptors.total() * k.features.descriptors.elemSize() +
             k.point_of_keypoint.capacity() * sizeof(int);
  }
  return total;
}

}  // namespace skinmap

#include "server/skin_map_records.h"

#include <cstring>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/slam/skin_map_file.h"

namespace skinmap::server {
namespace {

template <typename T>
void append(std::string& out, T value) {
  static_assert(std::is_arithmetic_v<T>);
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // the targets are little-endian (x86-64, arm64)
  out.append(bytes, sizeof(T));
}

}  // namespace

storage::NewSkinMap skin_map_record(const std::filesystem::path& skin_map_bin, storage::BlobStore& blobs) {
  const SavedSkinMap saved = read_skin_map(skin_map_bin);
  std::string points, descriptors;
  std::uint32_t index = 0;
  for (const MapPoint& p : saved.map.points()) {
    if (!p.valid) continue;
    append(points, p.position.x());
    append(points, p.position.y());
    append(points, p.position.z());
    for (int r = 0; r < p.descriptors.rows; ++r) {
      append(descriptors, index);
      const float* row = p.descriptors.ptr<float>(r);
      for (int c = 0; c < p.descriptors.cols; ++c) {
        descriptors.push_back(static_cast<char>(static_cast<unsigned char>(std::lround(row[c]))));
      }
    }
    ++index;
  }
  nlohmann::json keyframes = nlohmann::json::array();
  for (const Keyframe& k : saved.map.keyframes()) {
    keyframes.push_back({{"frame_index", k.frame_index},
                         {"T_world_camera", k.camera_from_world.inverse().to_row_major16()},
                         {"keypoints", k.features.size()}});
  }
  storage::NewSkinMap record;
  record.points = blobs.put_bytes(points);
  record.descriptors = blobs.put_bytes(descriptors);
  record.point_count = index;
  record.keyframes_json = keyframes.dump();
  return record;
}

}  // namespace skinmap::server

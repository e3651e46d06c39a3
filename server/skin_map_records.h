// The skin_maps row of a reconstruct job, decoded from the engine's skin_map.bin here
// (storage keeps plain bytes and numbers, no vision code). Blob layouts, little-endian:
//   points:      per valid map point, f64 x, y, z (world frame of the visit; mm when metric)
//   descriptors: per observation of those points, u32 point (index into the points blob),
//                u8 descriptor[128] (SIFT, quantised as the engine stores it)
// keyframes_json: [{"frame_index", "T_world_camera": 16 row-major numbers, "keypoints"}].
#pragma once

#include <filesystem>

#include "storage/blob_store.h"
#include "storage/records.h"

namespace skinmap::server {

// Throws Error(kInvalidData) when the file is not a valid skin map.
storage::NewSkinMap skin_map_record(const std::filesystem::path& skin_map_bin, storage::BlobStore& blobs);

}  // namespace skinmap::server

// skin_map.bin: the skin map on disk, a versioned little-endian binary format that
// storage keeps as one blob. Layout (version 1), every integer little-endian:
//
//   magic      8 bytes  "SKINMAP\0"
//   version    u32      1
//   flags      u32      bit 0: metric scale (mm), else arbitrary units
//   camera     u32 width, u32 height, f64 K[9] row-major, f64 distortion[5]
//   keyframes  u32 count, then per keyframe:
//                u64 frame index, f64 T_camera_world[16] row-major,
//                u32 keypoints, then per keypoint:
//                  f32 x, y (distorted px), f32 size, angle, response, i32 octave,
//                  f64 ideal x, y, u8 descriptor[128], i32 map point (-1 none)
//   points     u32 count, then per point:
//                u8 valid, f64 x, y, z, u32 observations, then per observation:
//                  u32 keyframe, u32 keypoint
//              (a point's descriptors are its observing keypoints' descriptors)
//   checksum   u64 FNV-1a of every byte before it
//
// Descriptors are stored as 8-bit: OpenCV's SIFT quantises them to integers 0..255
// before returning floats, so nothing is lost (the writer checks it).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/camera/camera_model.h"
#include "engine/slam/skin_map.h"

namespace skinmap {

struct SavedSkinMap {
  SkinMap map;
  CameraModel camera;
  bool metric = false;
};

inline constexpr std::uint32_t kSkinMapFormatVersion = 1;

std::vector<unsigned char> encode_skin_map(const SkinMap& map, const CameraModel& camera, bool metric);
// Throws Error(kInvalidData) naming what is wrong and at which byte offset.
SavedSkinMap decode_skin_map(const std::vector<unsigned char>& bytes, const std::string& source);

// Written to a temporary file beside `path`, flushed, then renamed: never half-written.
void write_skin_map(const std::filesystem::path& path, const SkinMap& map, const CameraModel& camera, bool metric);
SavedSkinMap read_skin_map(const std::filesystem::path& path);

}  // namespace skinmap

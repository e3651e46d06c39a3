#include "engine/slam/skin_map_file.h"

#include <cmath>
#include <cstring>

#include "engine/core/error.h"
#include "engine/core/file_util.h"

namespace skinmap {

namespace {

constexpr char kMagic[8] = {'S', 'K', 'I', 'N', 'M', 'A', 'P', '\0'};
// Sanity bounds so a corrupt count cannot make the reader allocate without limit.
constexpr std::uint32_t kMaxKeyframes = 1u << 20;
constexpr std::uint32_t kMaxKeypoints = 1u << 20;
constexpr std::uint32_t kMaxPoints = 1u << 26;
constexpr std::uint32_t kMaxObservations = 1u << 16;

std::uint64_t fnv1a(const unsigned char* data, std::size_t size) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= data[i];
    h *= 1099511628211ull;
  }
  return h;
}

class Writer {
 public:
  template <typename T>
  void put(T value) {
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));  // the format is little-endian, as are our targets
    bytes.insert(bytes.end(), raw, raw + sizeof(T));
  }
  std::vector<unsigned char> bytes;
};

class Reader {
 public:
  Reader(const std::vector<unsigned char>& bytes, std::size_t end, std::string source)
      : bytes_(bytes), end_(end), source_(std::move(source)) {}
  template <typename T>
  T get(const char* what) {
    if (offset_ + sizeof(T) > end_) fail(what, "the file ends early");
    T value;
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::uint32_t count(const char* what, std::uint32_t limit) {
    const auto n = get<std::uint32_t>(what);
    if (n > limit) fail(what, "count " + std::to_string(n) + " exceeds the format's limit " + std::to_string(limit));
    return n;
  }
  [[noreturn]] void fail(const std::string& what, const std::string& why) const {
    throw Error(ErrorKind::kInvalidData, "read skin map", source_ + " at byte " + std::to_string(offset_),
                what + ": " + why);
  }
  std::size_t offset() const { return offset_; }

 private:
  const std::vector<unsigned char>& bytes_;
  std::size_t end_;
  std::string source_;
  std::size_t offset_ = 0;
};

}  // namespace

std::vector<unsigned char> encode_skin_map(const SkinMap& map, const CameraModel& camera, bool metric) {
  Writer w;
  w.bytes.insert(w.bytes.end(), kMagic, kMagic + 8);
  w.put<std::uint32_t>(kSkinMapFormatVersion);
  w.put<std::uint32_t>(metric ? 1u : 0u);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(camera.width()));
  w.put<std::uint32_t>(static_cast<std::uint32_t>(camera.height()));
  for (double k : camera.k_row_major9()) w.put<double>(k);
  for (double d : camera.distortion()) w.put<double>(d);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(map.keyframe_count()));
  for (const Keyframe& k : map.keyframes()) {
    w.put<std::uint64_t>(k.frame_index);
    for (double v : k.camera_from_world.to_row_major16()) w.put<double>(v);
    w.put<std::uint32_t>(static_cast<std::uint32_t>(k.features.size()));
    for (std::size_t i = 0; i < k.features.size(); ++i) {
      const cv::KeyPoint& kp = k.features.keypoints[i];
      w.put<float>(kp.pt.x);
      w.put<float>(kp.pt.y);
      w.put<float>(kp.size);
      w.put<float>(kp.angle);
      w.put<float>(kp.response);
      w.put<std::int32_t>(kp.octave);
      w.put<double>(k.features.undistorted[i].x());
      w.put<double>(k.features.undistorted[i].y());
      const float* d = k.features.descriptors.ptr<float>(static_cast<int>(i));
      for (int j = 0; j < 128; ++j) {
        const float q = std::round(d[j]);
        if (q < 0.0f || q > 255.0f || std::abs(q - d[j]) > 1e-3f) {
          throw Error(ErrorKind::kInternal, "write skin map", "keyframe descriptor",
                      "a descriptor entry is not an 8-bit integer; the format would lose it");
        }
        w.put<std::uint8_t>(static_cast<std::uint8_t>(q));
      }
      w.put<std::int32_t>(k.point_of_keypoint[i]);
    }
  }
  w.put<std::uint32_t>(static_cast<std::uint32_t>(map.point_count()));
  for (const MapPoint& p : map.points()) {
    w.put<std::uint8_t>(p.valid ? 1 : 0);
    for (int i = 0; i < 3; ++i) w.put<double>(p.position[i]);
    w.put<std::uint32_t>(static_cast<std::uint32_t>(p.observations.size()));
    for (const MapObservation& o : p.observations) {
      w.put<std::uint32_t>(static_cast<std::uint32_t>(o.keyframe));
      w.put<std::uint32_t>(static_cast<std::uint32_t>(o.keypoint));
    }
  }
  w.put<std::uint64_t>(fnv1a(w.bytes.data(), w.bytes.size()));
  return std::move(w.bytes);
}

SavedSkinMap decode_skin_map(const std::vector<unsigned char>& bytes, const std::string& source) {
  if (bytes.size() < 16 + sizeof(std::uint64_t) || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    throw Error(ErrorKind::kInvalidData, "read skin map", source, "not a SkinMap skin map (magic bytes differ)");
  }
  const std::size_t body = bytes.size() - sizeof(std::uint64_t);
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + body, sizeof(stored));
  Reader r(bytes, body, source);
  for (int i = 0; i < 8; ++i) r.get<char>("magic");
  const auto version = r.get<std::uint32_t>("version");
  if (version != kSkinMapFormatVersion) {
    r.fail("version", "format version " + std::to_string(version) + " is not supported (this build reads " +
                          std::to_string(kSkinMapFormatVersion) + ")");
  }
  if (fnv1a(bytes.data(), body) != stored) r.fail("checksum", "the file is corrupt (checksum mismatch)");
  const auto flags = r.get<std::uint32_t>("flags");
  const auto width = r.get<std::uint32_t>("camera width");
  const auto height = r.get<std::uint32_t>("camera height");
  std::vector<double> K(9), distortion(5);
  for (double& k : K) k = r.get<double>("camera K");
  for (double& d : distortion) d = r.get<double>("camera distortion");
  SavedSkinMap saved{SkinMap{}, CameraModel::from_k(K, distortion, static_cast<int>(width), static_cast<int>(height),
                                                    source + ":/camera"),
                     (flags & 1u) != 0};
  const auto keyframes = r.count("keyframe count", kMaxKeyframes);
  std::vector<std::vector<int>> links(keyframes);
  for (std::uint32_t k = 0; k < keyframes; ++k) {
    Keyframe frame;
    frame.frame_index = r.get<std::uint64_t>("keyframe frame index");
    std::array<double, 16> m{};
    for (double& v : m) v = r.get<double>("keyframe pose");
    try {
      frame.camera_from_world = Rigid3::from_row_major16(m, 1e-6);
    } catch (const Error& e) {
      r.fail("keyframe " + std::to_string(k) + " pose", e.what());
    }
    const auto n = r.count("keypoint count", kMaxKeypoints);
    frame.features.descriptors.create(static_cast<int>(n), 128, CV_32F);
    links[k].resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      cv::KeyPoint kp;
      kp.pt.x = r.get<float>("keypoint x");
      kp.pt.y = r.get<float>("keypoint y");
      kp.size = r.get<float>("keypoint size");
      kp.angle = r.get<float>("keypoint angle");
      kp.response = r.get<float>("keypoint response");
      kp.octave = r.get<std::int32_t>("keypoint octave");
      frame.features.keypoints.push_back(kp);
      const double x = r.get<double>("ideal x");
      const double y = r.get<double>("ideal y");
      frame.features.undistorted.emplace_back(x, y);
      float* d = frame.features.descriptors.ptr<float>(static_cast<int>(i));
      for (int j = 0; j < 128; ++j) d[j] = r.get<std::uint8_t>("descriptor");
      links[k][i] = r.get<std::int32_t>("keypoint map point");
    }
    saved.map.add_keyframe(std::move(frame));
  }
  const auto points = r.count("point count", kMaxPoints);
  for (std::uint32_t p = 0; p < points; ++p) {
    const bool valid = r.get<std::uint8_t>("point valid") != 0;
    Eigen::Vector3d x;
    for (int i = 0; i < 3; ++i) x[i] = r.get<double>("point position");
    const int index = saved.map.add_point(x);
    const auto observations = r.count("observation count", kMaxObservations);
    for (std::uint32_t o = 0; o < observations; ++o) {
      const auto k = r.get<std::uint32_t>("observation keyframe");
      const auto i = r.get<std::uint32_t>("observation keypoint");
      if (k >= keyframes || i >= links[k].size()) r.fail("observation", "refers to a keyframe or keypoint that does not exist");
      if (links[k][i] != index) r.fail("observation", "disagrees with the keyframe's keypoint-to-point link");
      saved.map.add_observation(index, static_cast<int>(k), static_cast<int>(i));
    }
    if (!valid) saved.map.invalidate_point(index);
  }
  if (r.offset() != body) r.fail("end", "unexpected bytes after the last point");
  return saved;
}

void write_skin_map(const std::filesystem::path& path, const SkinMap& map, const CameraModel& camera, bool metric) {
  const std::vector<unsigned char> bytes = encode_skin_map(map, camera, metric);
  write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

SavedSkinMap read_skin_map(const std::filesystem::path& path) {
  const std::string raw = read_file_limited(path, 4ull << 30);
  const std::vector<unsigned char> bytes(raw.begin(), raw.end());
  return decode_skin_map(bytes, path.string());
}

}  // namespace skinmap

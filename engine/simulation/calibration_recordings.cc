#include "engine/simulation/calibration_recordings.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/io/session_write.h"
#include "engine/simulation/mip_texture.h"

namespace skinmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string name6(int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06d.png", i);
  return buf;
}

nlohmann::json row16(const Rigid3& r) {
  const auto a = r.to_row_major16();
  return nlohmann::json(std::vector<double>(a.begin(), a.end()));
}

// A printed checkerboard: inner corners and square side.
struct Board {
  int inner_x = 0, inner_y = 0;
  double square_mm = 0.0;
  Eigen::Vector3d centre() const { return Eigen::Vector3d(inner_x * square_mm / 2, inner_y * square_mm / 2, 0); }
  nlohmann::json to_json() const { return {{"inner_corners", {inner_x, inner_y}}, {"square_mm", square_mm}}; }
};
Board intrinsics_board(const CalibrationOptions& o) { return {o.inner_corners_x, o.inner_corners_y, o.square_mm}; }
Board stand_board(const CalibrationOptions& o) { return {o.inner_corners_x, o.inner_corners_y, o.wall_square_mm}; }

// The printed pattern with a white margin, as a texture in pattern coordinates, so the
// renderer filters it like the skin (no jagged edges that would bias corner detection).
// 64 texels per square, the margin a whole number of squares: every square edge stays
// on a texel boundary in the mip levels a camera view samples (up to 1/16 square), so
// the box-filtered, bilinearly read edge is centred where it is printed. With 0.01 mm
// texels on 0.5 mm squares, edges fell inside coarse texels and corners moved by
// ~0.1 px depending on where they lay on the board, a pattern no calibration averages out.
MipTexture board_texture(const Board& o) {
  const double texel = o.square_mm / 64, margin = o.square_mm * 2;
  const double u0 = -o.square_mm - margin, v0 = -o.square_mm - margin;
  const double w = (o.inner_x + 1) * o.square_mm + 2 * margin;
  const double h = (o.inner_y + 1) * o.square_mm + 2 * margin;
  cv::Mat img(static_cast<int>(std::lround(h / texel)), static_cast<int>(std::lround(w / texel)), CV_16U);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const double u = u0 + (x + 0.5) * texel, v = v0 + (y + 0.5) * texel;
      const int a = static_cast<int>(std::floor(u / o.square_mm)), b = static_cast<int>(std::floor(v / o.square_mm));
      const bool on_board = a >= -1 && a <= o.inner_x - 1 && b >= -1 && b <= o.inner_y - 1;
      const bool black = on_board && ((a + b) % 2 + 2) % 2 == 0;
      img.at<std::uint16_t>(y, x) = black ? 2500 : 52000;
    }
  }
  return MipTexture(img, u0, v0, texel);
}

inline float hash_noise(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdull;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ull;
  x ^= x >> 33;
  return static_cast<float>(x & 0xFFFFFF) / 16777216.0f - 0.5f;
}

// Grey camera view of the pattern (pattern z = 0, +z away from the camera) seen from
// `pattern_from_camera`; beyond the pattern lies a darker stand or tank floor.
cv::Mat render_pattern(const CameraModel& camera, const cv::Mat& rays, const MipTexture& tex,
                       const Rigid3& pattern_from_camera, std::uint64_t seed) {
  cv::Mat out(camera.height(), camera.width(), CV_8UC3);
  const Eigen::Matrix3d R = pattern_from_camera.rotation_matrix();
  const Eigen::Vector3d c = pattern_from_camera.translation;
  const double f = camera.fx();
  cv::parallel_for_(cv::Range(0, out.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const auto* ray = rays.ptr<cv::Vec3f>(y);
      auto* o = out.ptr<cv::Vec3b>(y);
      for (int x = 0; x < out.cols; ++x) {
        const Eigen::Vector3d d = R * Eigen::Vector3d(ray[x][0], ray[x][1], ray[x][2]);
        float value = 0.1f;
        if (d.z() > 1e-6) {
          const double t = -c.z() / d.z();
          const Eigen::Vector3d p = c + t * d;
          const double fp = std::hypot(t / f, 0.7 * t / f) / std::max(0.2, d.z());
          float s = 0.0f;
          tex.sample(p.x(), p.y(), fp, &s);
          const bool on = p.x() >= tex.u0() && p.y() >= tex.v0() && p.x() <= tex.u0() + tex.width_mm() &&
                          p.y() <= tex.v0() + tex.height_mm();
          value = on ? s : 0.1f;
        }
        const double rr = std::hypot(x - camera.cx(), y - camera.cy()) / camera.fx();
        value *= static_cast<float>(0.9 - 0.3 * rr * rr);
        const std::uint64_t key = seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(y * out.cols + x);
        const float v = std::clamp(std::pow(std::max(0.0f, value), 1.0f / 2.2f) * 255.0f + 6.0f * hash_noise(key), 0.0f, 255.0f);
        const auto b = static_cast<std::uint8_t>(v);
        o[x] = cv::Vec3b(b, b, b);
      }
    }
  });
  return out;
}

bool all_corners_visible(const CameraModel& camera, const Rigid3& camera_from_pattern, const Board& o) {
  for (int j = -1; j <= o.inner_y; ++j) {
    for (int i = -1; i <= o.inner_x; ++i) {
      const auto px = camera.project(camera_from_pattern * Eigen::Vector3d(i * o.square_mm, j * o.square_mm, 0));
      if (!px || !camera.in_image(*px, 25.0)) return false;
    }
  }
  return true;
}

Rigid3 random_view(std::mt19937& rng, double distance_lo, double distance_hi, double max_tilt_deg,
                   double max_yaw_deg, const Board& board) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double yaw = (2 * uni(rng) - 1) * max_yaw_deg * kPi / 180;
  const double tilt = uni(rng) * max_tilt_deg * kPi / 180, tilt_dir = uni(rng) * 2 * kPi;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(tilt_dir), std::sin(tilt_dir), 0)) *
                             Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const Eigen::Vector3d centre_pattern = board.centre();
  const double dist = distance_lo + (distance_hi - distance_lo) * uni(rng);
  const Eigen::Vector3d offset((2 * uni(rng) - 1) * 4.0, (2 * uni(rng) - 1) * 3.0, dist);
  // camera_from_pattern: the pattern centre lands at `offset` in the camera frame.
  return Rigid3::from_rotation_matrix(R, offset - R * centre_pattern);
}

// A view of a careful calibration session: the board centre at a random pixel of the
// whole image, tilted 20-45 deg from facing the camera (from the line of sight, so that
// views at the image edge are not foreshortened beyond detection), any in-plane
// rotation. Views that cut the image edge are redrawn by the caller.
Rigid3 field_covering_view(std::mt19937& rng, const CameraModel& camera, const Board& board) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double yaw = (2 * uni(rng) - 1) * kPi;
  const double tilt = (20.0 + 25.0 * uni(rng)) * kPi / 180, tilt_dir = uni(rng) * 2 * kPi;
  const Eigen::Vector2d pixel(uni(rng) * camera.width(), uni(rng) * camera.height());
  const Eigen::Vector3d ray = camera.unproject(pixel).normalized();
  const Eigen::Matrix3d facing = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix();
  const Eigen::Matrix3d R = facing *
                            (Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(tilt_dir), std::sin(tilt_dir), 0)) *
                             Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const double dist = 18.0 + 10.0 * uni(rng);
  const Eigen::Vector3d centre_pattern = board.centre();
  return Rigid3::from_rotation_matrix(R, ray * (dist / ray.z()) - R * centre_pattern);
}

// Multiplicative speckle of mean 1: the magnitude of a complex Gaussian field blurred
// over about one resolution cell (Rayleigh distributed).
cv::Mat speckle_field(int rows, int cols, std::uint64_t seed) {
  cv::Mat re(rows, cols, CV_32F), im(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const std::uint64_t key = seed * 0xD1B54A32D192ED03ull + static_cast<std::uint64_t>(r * cols + c) * 4;
      const double u1 = 0.5 - hash_noise(key), u2 = hash_noise(key + 1) + 0.5;
      const double u3 = 0.5 - hash_noise(key + 2), u4 = hash_noise(key + 3) + 0.5;
      re.at<float>(r, c) = static_cast<float>(std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2));
      im.at<float>(r, c) = static_cast<float>(std::sqrt(-2 * std::log(u3)) * std::cos(2 * kPi * u4));
    }
  }
  cv::GaussianBlur(re, re, cv::Size(0, 0), 1.5, 0.8);
  cv::GaussianBlur(im, im, cv::Size(0, 0), 1.5, 0.8);
  cv::Mat magnitude;
  cv::magnitude(re, im, magnitude);
  return magnitude / cv::mean(magnitude)[0];
}

struct WallView {
  bool dropout = false;
  double dropout_begin_mm = 0, dropout_end_mm = 0;
  bool ambiguous = false;
};

// The tank seen by the probe: the floor's specular echo (0.25 mm sigma pulse, weaker at
// oblique incidence), its ring-down, its reverberation at twice the range, speckle.
cv::Mat render_single_wall(const Rigid3& pattern_from_image, const CalibrationOptions& o, const WallView& view,
                           std::uint64_t seed) {
  cv::Mat us(o.ultrasound_height, o.ultrasound_width, CV_8U);
  const Eigen::Matrix3d R = pattern_from_image.rotation_matrix();
  const double cos_beam = std::max(0.3, R(2, 1));
  const double incidence = std::pow(std::max(0.0, R(2, 1)), 4.0);
  const cv::Mat speckle = o.wall_speckle ? speckle_field(us.rows, us.cols, seed) : cv::Mat();
  for (int c = 0; c < us.cols; ++c) {
    const double x = c * o.ultrasound_spacing_mm;
    const double range = (o.wall_depth_mm - (pattern_from_image * Eigen::Vector3d(x, 0, 0)).z()) / cos_beam;
    const bool shadowed = view.dropout && x >= view.dropout_begin_mm && x < view.dropout_end_mm;
    for (int r = 0; r < us.rows; ++r) {
      const double y = r * o.ultrasound_spacing_mm;
      const double along_beam = y - range;
      double echo = 0.0;
      if (!shadowed) {
        echo = 215.0 * incidence * std::exp(-0.5 * std::pow(along_beam / 0.25, 2));
        echo += 60.0 * incidence * std::exp(-0.5 * std::pow((along_beam - 1.2) / 0.5, 2)) * (along_beam > 0 ? 1.0 : 0.0);
        echo += o.wall_reverberation * 215.0 * incidence * std::exp(-0.5 * std::pow((y - 2 * range) / 0.3, 2));
      }
      if (view.ambiguous) {  // a submerged plate edge, as bright as the floor
        echo += 215.0 * incidence * std::exp(-0.5 * std::pow((y - (0.75 * range + 0.004 * (x - 15) * 10)) / 0.25, 2));
      }
      const float s = o.wall_speckle ? speckle.at<float>(r, c) : 1.0f;
      const std::uint64_t key = seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(r * us.cols + c);
      const double background = 12.0 + (along_beam > 0 ? 25.0 : 0.0);
      const double v = echo * (0.6 + 0.4 * s) + background * s + 16.0 * hash_noise(key);
      us.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
    }
  }
  return us;
}

}  // namespace

std::string CalibrationOptions::check() const {
  if (checkerboard_views < 3 || checkerboard_views > 500) return "checkerboard_views";
  if (single_wall_views < 3 || single_wall_views > 500) return "single_wall_views";
  if (inner_corners_x < 2 || inner_corners_y < 2 || inner_corners_x > 30 || inner_corners_y > 30) return "inner_corners";
  if (!(square_mm > 0.05 && square_mm < 10)) return "square_mm";
  if (!(wall_square_mm > 0.05 && wall_square_mm < 10)) return "wall_square_mm";
  if (!(wall_depth_mm > 1 && wall_depth_mm < 40)) return "wall_depth_mm";
  if (!(wall_reverberation >= 0 && wall_reverberation <= 1)) return "wall_reverberation";
  if (!(wall_dropout_fraction >= 0 && wall_dropout_fraction <= 1)) return "wall_dropout_fraction";
  if (wall_ambiguous_views < 0 || wall_ambiguous_views > single_wall_views) return "wall_ambiguous_views";
  if (!(wall_max_tilt_deg >= 0 && wall_max_tilt_deg <= 40)) return "wall_max_tilt_deg";
  if (!(wall_min_distance_mm >= 10 && wall_max_distance_mm >= wall_min_distance_mm && wall_max_distance_mm <= 60)) {
    return "wall_min_distance_mm";
  }
  return "";
}

nlohmann::json write_calibration_recordings(const std::filesystem::path& session_dir, const CameraModel& camera,
                                            const Rigid3& camera_from_image, const CalibrationOptions& o,
                                            unsigned seed) {
  if (const std::string bad = o.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "write calibration recordings", bad, "the value is out of range");
  }
  namespace fs = std::filesystem;
  const fs::path root = session_dir / "calibration";
  fs::create_directories(root / "checkerboard");
  fs::create_directories(root / "single-wall" / "camera");
  fs::create_directories(root / "single-wall" / "ultrasound");
  const Board board = intrinsics_board(o), stand = stand_board(o);
  write_json_file(root / "checkerboard.json", board.to_json());
  write_json_file(root / "single-wall.json",
                  {{"checkerboard", stand.to_json()},
                   {"wall_depth_mm", o.wall_depth_mm},
                   {"wall_plane", "parallel to the pattern, wall_depth_mm below it (on the side away from the camera); "
                                  "pattern frame: corner (i, j) at (i*square_mm, j*square_mm, 0), +z away from the camera"}});
  cv::Mat rays(camera.height(), camera.width(), CV_32FC3);
  for (int y = 0; y < rays.rows; ++y) {
    for (int x = 0; x < rays.cols; ++x) {
      const Eigen::Vector3d d = camera.unproject(Eigen::Vector2d(x, y));
      rays.at<cv::Vec3f>(y, x) = cv::Vec3f(static_cast<float>(d.x()), static_cast<float>(d.y()), static_cast<float>(d.z()));
    }
  }
  const MipTexture tex = board_texture(board);
  std::mt19937 rng(seed * 101u + 7u);
  nlohmann::json checker_poses = nlohmann::json::array();
  for (int i = 0; i < o.checkerboard_views; ++i) {
    Rigid3 camera_from_pattern;
    do {
      camera_from_pattern = o.checkerboard_cover_field ? field_covering_view(rng, camera, board)
                                                       : random_view(rng, 20.0, 28.0, 30.0, 180.0, board);
    } while (!all_corners_visible(camera, camera_from_pattern, board));
    write_png(root / "checkerboard" / name6(i),
              render_pattern(camera, rays, tex, camera_from_pattern.inverse(), seed * 1000ull + static_cast<unsigned>(i)));
    checker_poses.push_back(row16(camera_from_pattern));
  }
  // Single wall: the probe over a tank whose flat floor lies wall_depth_mm below the
  // pattern; the camera sees the pattern, the ultrasound the floor as a bright line.
  // The single-wall poses get their own generator, so that the checkerboard session's
  // options do not move them.
  rng.seed(seed * 149u + 3u);
  const MipTexture stand_tex = board_texture(stand);
  nlohmann::json wall_poses = nlohmann::json::array();
  std::vector<int> dropout_views, ambiguous_views;
  std::mt19937 realism(seed * 131u + 11u);
  const double width_mm = o.ultrasound_width * o.ultrasound_spacing_mm;
  const double depth_mm = o.ultrasound_height * o.ultrasound_spacing_mm;
  for (int i = 0; i < o.single_wall_views; ++i) {
    Rigid3 camera_from_pattern, pattern_from_image;
    for (;;) {
      camera_from_pattern = random_view(rng, o.wall_min_distance_mm, o.wall_max_distance_mm, o.wall_max_tilt_deg, 40.0, stand);
      if (!all_corners_visible(camera, camera_from_pattern, stand)) continue;
      pattern_from_image = camera_from_pattern.inverse() * camera_from_image;
      // The floor must cross the whole image width well inside the depth range.
      bool ok = true;
      for (const double x : {0.0, width_mm}) {
        const Eigen::Vector3d p0 = pattern_from_image * Eigen::Vector3d(x, 0, 0);
        const Eigen::Vector3d dir = pattern_from_image.rotate(Eigen::Vector3d::UnitY());
        if (dir.z() < 0.5) { ok = false; break; }
        const double depth = (o.wall_depth_mm - p0.z()) / dir.z();
        ok = ok && depth > 3.0 && depth < depth_mm - 3.0;
      }
      if (ok) break;
    }
    write_png(root / "single-wall" / "camera" / name6(i),
              render_pattern(camera, rays, stand_tex, camera_from_pattern.inverse(), seed * 2000ull + static_cast<unsigned>(i)));
    // A separate generator, so that the poses do not depend on the realism options.
    WallView view;
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    view.dropout = uni(realism) < o.wall_dropout_fraction;
    view.dropout_begin_mm = uni(realism) * 0.75 * width_mm;
    view.dropout_end_mm = view.dropout_begin_mm + 0.25 * width_mm;
    view.ambiguous = i >= o.single_wall_views - o.wall_ambiguous_views;
    if (view.dropout) dropout_views.push_back(i);
    if (view.ambiguous) ambiguous_views.push_back(i);
    const cv::Mat us = render_single_wall(pattern_from_image, o, view, seed * 3000ull + static_cast<unsigned>(i));
    write_png(root / "single-wall" / "ultrasound" / name6(i), us);
    wall_poses.push_back(row16(camera_from_pattern.inverse()));
  }
  return {{"checkerboard_T_camera_board", checker_poses},
          {"single_wall_T_pattern_camera", wall_poses},
          {"single_wall_dropout_views", dropout_views},
          {"single_wall_ambiguous_views", ambiguous_views},
          {"wall_depth_mm", o.wall_depth_mm},
          {"square_mm", o.square_mm},
          {"wall_square_mm", o.wall_square_mm},
          {"T_camera_image", row16(camera_from_image)}};
}

}  // namespace skinmap::sim

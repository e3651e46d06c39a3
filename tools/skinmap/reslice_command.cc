// skinmap reslice: a plane through a compounded volume, sampled with trilinear
// interpolation, to an 8-bit PNG or raw float32. The plane is given by a point, a
// normal and an in-plane direction (mm, the volume's world frame), or is the plane of
// one frame of a session placed by a poses.json.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <string>

#include <opencv2/core.hpp>

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/io/metaimage.h"
#include "engine/io/poses_file.h"
#include "engine/io/session_bundle.h"
#include "engine/io/session_write.h"
#include "engine/volume/reslice.h"
#include "engine/volume/session_frame_source.h"
#include "engine/volume/volume_grid.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct ResliceOptions {
  std::string volume, out, mask, point, normal, in_plane, size, session, poses;
  double pixel_mm = 0.0;
  int frame = -1;
};

bool parse_vector(const std::string& text, Eigen::Vector3d& v) {
  char tail = 0;
  return std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &v.x(), &v.y(), &v.z(), &tail) == 3 && v.allFinite();
}

bool parse_size(const std::string& text, int& width, int& height) {
  char tail = 0;
  return std::sscanf(text.c_str(), "%dx%d%c", &width, &height, &tail) == 2 && width > 0 && height > 0 &&
         width <= 16384 && height <= 16384;
}

enum class Format { kPng, kRaw };

int run_reslice(const ResliceOptions& o, const GlobalOptions& global) {
  const auto usage = [](const std::string& why) {
    std::fprintf(stderr, "skinmap reslice: %s\n", why.c_str());
    return kExitUsage;
  };
  const std::string ext = std::filesystem::path(o.out).extension().string();
  if (ext != ".png" && ext != ".raw")
    return usage("--out must end in .png (8-bit) or .raw (float32), got '" + o.out + "'");
  const Format format = ext == ".png" ? Format::kPng : Format::kRaw;
  const bool by_frame = !o.session.empty() || !o.poses.empty() || o.frame >= 0;
  const bool by_plane = !o.point.empty() || !o.normal.empty() || !o.in_plane.empty();
  if (by_frame == by_plane)
    return usage("give either --point, --normal and --in-plane, or --session, --poses and --frame");
  if (by_frame && (o.session.empty() || o.poses.empty() || o.frame < 0))
    return usage("a frame's plane needs all of --session, --poses and --frame N (N >= 0)");
  Eigen::Vector3d point, normal, in_plane;
  if (by_plane) {
    if (!parse_vector(o.point, point)) return usage("--point must be X,Y,Z in mm, got '" + o.point + "'");
    if (!parse_vector(o.normal, normal)) return usage("--normal must be X,Y,Z, got '" + o.normal + "'");
    if (!parse_vector(o.in_plane, in_plane)) return usage("--in-plane must be X,Y,Z, got '" + o.in_plane + "'");
  }
  int width = 0, height = 0;
  if (!o.size.empty() && !parse_size(o.size, width, height))
    return usage("--size must be WIDTHxHEIGHT (1..16384 each), got '" + o.size + "'");
  if (o.pixel_mm < 0 || !std::isfinite(o.pixel_mm)) return usage("--pixel-mm must be > 0");
  if (by_frame && (!o.size.empty() || o.pixel_mm > 0))
    return usage("--size and --pixel-mm apply to --point/--normal planes; a frame's plane has the frame's pixels");

  const Volume8 volume = read_volume_mha(o.volume);
  ReslicePlane plane;
  if (by_plane) {
    const double pixel =
        o.pixel_mm > 0 ? o.pixel_mm : std::min({volume.spacing[0], volume.spacing[1], volume.spacing[2]});
    if (o.size.empty()) {
      // Square, as wide as the volume's diagonal: every section through the point fits.
      double diagonal = 0.0;
      for (int a = 0; a < 3; ++a) diagonal += std::pow(volume.dims[a] * volume.spacing[a], 2);
      width = height = std::min(16384, static_cast<int>(std::ceil(std::sqrt(diagonal) / pixel)) + 1);
    }
    plane = plane_from_normal(point, normal, in_plane, pixel, width, height);
  } else {
    SessionBundle bundle = SessionBundle::open(o.session, BundleOptions{}, Progress::none());
    const PosesFile poses = read_poses_file(o.poses);
    SessionFrameSource source(bundle, poses);
    if (o.frame >= source.frame_count())
      throw Error(ErrorKind::kInvalidData, "reslice at a frame", "--frame " + std::to_string(o.frame),
                  "the session has " + std::to_string(source.frame_count()) + " frames");
    const auto pose = source.reference_from_pixel(o.frame);
    if (!pose)
      throw Error(ErrorKind::kInvalidData, "reslice at a frame", o.poses + ": frame " + std::to_string(o.frame),
                  "the frame has no pose");
    plane = plane_from_frame(*pose, source.width(), source.height());
  }
  const ResliceOutput r = reslice(volume, plane);
  if (format == Format::kPng) {
    write_png(o.out, r.image);
  } else {
    // Row-major float32 in the machine's byte order (little-endian on every platform
    // we build for); the size is in the result line.
    const cv::Mat samples = r.samples.isContinuous() ? r.samples : r.samples.clone();
    write_file_atomically(
        o.out, std::string_view(reinterpret_cast<const char*>(samples.data), samples.total() * sizeof(float)));
  }
  if (!o.mask.empty()) write_png(o.mask, r.valid);
  const int valid = cv::countNonZero(r.valid);
  const double mean = valid > 0 ? cv::mean(r.samples, r.valid)[0] : 0.0;
  const double pixel = plane.step_x.norm();
  if (global.json) {
    print_json_line({{"type", "result"},
                     {"command", "reslice"},
                     {"out", o.out},
                     {"format", format == Format::kPng ? "png-u8" : "raw-float32"},
                     {"width", plane.width},
                     {"height", plane.height},
                     {"pixel_mm", pixel},
                     {"origin_mm", {plane.origin.x(), plane.origin.y(), plane.origin.z()}},
                     {"step_x_mm", {plane.step_x.x(), plane.step_x.y(), plane.step_x.z()}},
                     {"step_y_mm", {plane.step_y.x(), plane.step_y.y(), plane.step_y.z()}},
                     {"inside_fraction", double(valid) / double(plane.width) / double(plane.height)},
                     {"mean_inside", mean}});
  } else {
    std::printf("%s: %dx%d at %.3g mm per pixel, %.1f%% inside the volume, mean %.2f there\n", o.out.c_str(),
                plane.width, plane.height, pixel, 100.0 * valid / (double(plane.width) * plane.height), mean);
  }
  return kExitOk;
}

}  // namespace

CommandRunner add_reslice_command(CLI::App& app, const GlobalOptions& global) {
  auto o = std::make_shared<ResliceOptions>();
  CLI::App* cmd = app.add_subcommand("reslice", "Sample a plane through a volume (trilinear) to PNG or raw float");
  cmd->footer(
      "Plane: --point X,Y,Z --normal X,Y,Z --in-plane X,Y,Z (mm, the volume's world frame; output\n"
      "pixel (0,0) is the corner, columns run along --in-plane projected onto the plane, rows along\n"
      "normal x in-plane, the point is the image centre), or --session BUNDLE --poses poses.json\n"
      "--frame N (the plane and pixels of frame N). Output by extension: .png (8-bit, rounded) or\n"
      ".raw (float32, row-major, little-endian). Pixels outside the volume are 0; --mask marks the\n"
      "inside ones. Exit code 0: written; 1: bad input; 2: usage.");
  cmd->add_option("--volume", o->volume, "Volume to reslice (.mha)")->required();
  cmd->add_option("--out", o->out, "Output image (.png or .raw)")->required();
  cmd->add_option("--mask", o->mask, "Also write a PNG: 255 where the sample lies inside the volume");
  cmd->add_option("--point", o->point, "X,Y,Z: centre of the plane, mm");
  cmd->add_option("--normal", o->normal, "X,Y,Z: plane normal");
  cmd->add_option("--in-plane", o->in_plane, "X,Y,Z: direction of the output columns (projected onto the plane)");
  cmd->add_option("--pixel-mm", o->pixel_mm, "Output pixel size in mm (default: the smallest voxel spacing)");
  cmd->add_option("--size", o->size, "WIDTHxHEIGHT in pixels (default: square, the volume's diagonal)");
  cmd->add_option("--session", o->session, "Session folder or archive (with --poses and --frame)");
  cmd->add_option("--poses", o->poses, "poses.json with T_world_image per frame");
  cmd->add_option("--frame", o->frame, "Frame index whose plane to reslice");
  return [o, &global] { return run_reslice(*o, global); };
}

}  // namespace skinmap::cli

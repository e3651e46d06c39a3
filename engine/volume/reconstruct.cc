#include "engine/volume/reconstruct.h"

#include <string>

#include "engine/core/error.h"
#include "engine/volume/output_extent.h"

namespace skinmap {

VolumeGrid automatic_grid(const FrameSource& source, const ReconstructionOptions& options) {
  std::vector<Eigen::Matrix4d> poses;
  for (int f = 0; f < source.frame_count(); ++f)
    if (const auto m = source.reference_from_pixel(f)) poses.push_back(*m);
  if (poses.empty())
    throw Error(ErrorKind::kInvalidData, "reconstruct a volume", "frames", "no frame has a pose");
  const double spacing = options.spacing_mm > 0 ? options.spacing_mm : mean_pixel_size(poses.front());
  return output_extent_from_frames(poses, source.width(), source.height(), options.clip, spacing);
}

ReconstructionResult reconstruct(FrameSource& source, const ReconstructionOptions& options,
                                 const std::optional<VolumeGrid>& grid, Progress& progress,
                                 const std::vector<bool>& skip) {
  if (const std::string bad = options.check(); !bad.empty())
    throw Error(ErrorKind::kInvalidArgument, "reconstruct a volume", "options", bad);
  const VolumeGrid g = grid ? *grid : automatic_grid(source, options);
  Compounder compounder(g, options, source.width(), source.height());
  ReconstructionResult result;
  result.accumulator_bytes = Compounder::memory_bytes(g);
  std::vector<std::uint8_t> pixels;
  progress.begin("compound frames", source.frame_count());
  for (int f = 0; f < source.frame_count(); ++f) {
    progress.check_cancelled();
    if (!source.read_next(pixels))
      throw Error(ErrorKind::kInvalidData, "reconstruct a volume", "frame " + std::to_string(f),
                  "the source ended after " + std::to_string(f) + " of " + std::to_string(source.frame_count()) +
                      " frames");
    const auto pose = source.reference_from_pixel(f);
    const bool left_out = f < static_cast<int>(skip.size()) && skip[static_cast<std::size_t>(f)];
    if (!pose || left_out) {
      if (!pose) ++result.frames_skipped;
    } else {
      compounder.add_frame(pixels.data(), *pose);
      ++result.frames_used;
    }
    progress.advance();
  }
  progress.end();
  result.compounded = compounder.finish();
  if (options.fill.method != HoleFillMethod::kNone) {
    const std::vector<std::uint8_t> hit = hit_mask(result.compounded.weight);
    result.holes = fill_holes(g, result.compounded.voxels, hit, options.fill, options.threads, progress);
  }
  return result;
}

}  // namespace skinmap

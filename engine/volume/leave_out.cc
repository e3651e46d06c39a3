#include "engine/volume/leave_out.h"

#include <cmath>
#include <limits>
#include <map>
#include <string>

#include "engine/core/error.h"
#include "engine/volume/clip_mask.h"
#include "engine/volume/reslice.h"

namespace skinmap {
namespace {

bool left_out(int frame, int every) { return (frame + 1) % every == 0; }

// Passes frames through to reconstruct() and keeps a copy of the left-out ones.
class KeepingSource : public FrameSource {
 public:
  KeepingSource(FrameSource& inner, int every) : inner_(inner), every_(every) {}
  int frame_count() const override { return inner_.frame_count(); }
  int width() const override { return inner_.width(); }
  int height() const override { return inner_.height(); }
  std::optional<Eigen::Matrix4d> reference_from_pixel(int frame) const override {
    return inner_.reference_from_pixel(frame);
  }
  bool read_next(std::vector<std::uint8_t>& pixels) override {
    if (!inner_.read_next(pixels)) return false;
    if (left_out(next_, every_) && inner_.reference_from_pixel(next_)) kept[next_] = pixels;
    ++next_;
    return true;
  }
  std::map<int, std::vector<std::uint8_t>> kept;

 private:
  FrameSource& inner_;
  int every_;
  int next_ = 0;
};

}  // namespace

std::string LeaveOutOptions::check() const {
  if (every < 2) return "every: must be >= 2 (every k-th frame is left out)";
  if (min_pixels < 2) return "min_pixels: must be >= 2";
  return {};
}

double normalized_cross_correlation(const std::vector<float>& a, const std::vector<std::uint8_t>& b,
                                    const std::vector<std::uint8_t>& mask) {
  double n = 0, sa = 0, sb = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i]) continue;
    ++n;
    sa += a[i];
    sb += b[i];
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (n < 2) return nan;
  const double ma = sa / n, mb = sb / n;
  double ab = 0, aa = 0, bb = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i]) continue;
    const double da = a[i] - ma, db = b[i] - mb;
    ab += da * db;
    aa += da * da;
    bb += db * db;
  }
  if (aa <= 0 || bb <= 0) return nan;
  return ab / std::sqrt(aa * bb);
}

LeaveOutResult validate_leave_out(FrameSource& source, const ReconstructionOptions& options,
                                  const LeaveOutOptions& leave_out, const std::optional<VolumeGrid>& grid,
                                  Progress& progress) {
  if (const std::string bad = leave_out.check(); !bad.empty())
    throw Error(ErrorKind::kInvalidArgument, "validate by leaving frames out", "options", bad);
  std::vector<bool> skip(static_cast<std::size_t>(source.frame_count()), false);
  for (int f = 0; f < source.frame_count(); ++f) skip[static_cast<std::size_t>(f)] = left_out(f, leave_out.every);
  KeepingSource keeping(source, leave_out.every);
  LeaveOutResult result;
  // The grid comes from every frame's pose, so the left-out planes lie inside it.
  result.reconstruction = reconstruct(keeping, options, grid, progress, skip);
  const CompoundedVolume& c = result.reconstruction.compounded;
  const Volume8 volume = make_volume8(c.grid, c.voxels);
  // Data voxels: hit by a frame, or given a value by hole filling (a filled hole left
  // at 0 counts as empty, which only drops it from the comparison).
  std::vector<std::uint8_t> data(c.voxels.size());
  for (std::size_t v = 0; v < data.size(); ++v) data[v] = c.weight[v] > 0.0f || c.voxels[v] != 0;
  const ClipMask mask = make_clip_mask(source.width(), source.height(), options.clip, options.fan);
  const int w = source.width(), h = source.height();
  double sum = 0.0;
  result.min_ncc = std::numeric_limits<double>::infinity();
  progress.begin("compare left-out frames", static_cast<std::int64_t>(keeping.kept.size()));
  for (const auto& [frame, pixels] : keeping.kept) {
    progress.check_cancelled();
    const ResliceOutput r = reslice(volume, plane_from_frame(*source.reference_from_pixel(frame), w, h), &data);
    std::vector<float> samples(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
    std::vector<std::uint8_t> compare(samples.size(), 0);
    LeftOutFrame out;
    out.frame = frame;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
        samples[i] = r.samples.at<float>(y, x);
        compare[i] = r.valid.at<std::uint8_t>(y, x) != 0 && mask.contains(x, y);
        out.compared_pixels += compare[i];
      }
    out.ncc = out.compared_pixels >= leave_out.min_pixels ? normalized_cross_correlation(samples, pixels, compare)
                                                          : std::numeric_limits<double>::quiet_NaN();
    if (std::isfinite(out.ncc)) {
      ++result.frames_compared;
      sum += out.ncc;
      result.min_ncc = std::min(result.min_ncc, out.ncc);
    }
    result.frames.push_back(out);
    progress.advance();
  }
  progress.end();
  if (result.frames_compared == 0) {
    result.mean_ncc = result.min_ncc = std::numeric_limits<double>::quiet_NaN();
  } else {
    result.mean_ncc = sum / result.frames_compared;
  }
  return result;
}

}  // namespace skinmap

// Surfaces of segmented structures and their measurement, and VTK image (.vti) output.
// The only engine folder that uses VTK; VTK types stay behind these functions so that
// callers compile without VTK headers.
//
// Surfaces are contoured with VTK's flying edges from the segmentation's grey field at
// its threshold (sub-voxel placement), on a field padded by one background voxel so a
// structure touching the grid's edge still gives a closed surface (a volume needs one).
// Volume and area come from vtkMassProperties (divergence theorem over the triangles).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>

#include "engine/io/metaimage.h"
#include "engine/surface/segmentation.h"

namespace skinmap {

struct SurfaceMeasures {
  double volume_ml = 0.0;
  double area_mm2 = 0.0;
  std::int64_t triangles = 0;
};

// A triangle mesh in the world frame (mm). Movable; not copyable.
class Surface {
 public:
  Surface();
  ~Surface();
  Surface(Surface&&) noexcept;
  Surface& operator=(Surface&&) noexcept;

  std::int64_t triangle_count() const;
  SurfaceMeasures measure() const;

  // Binary STL / VTK XML PolyData (.vtp, zlib). Atomic: a reader sees the old file or
  // the new one. Throw Error(kIo) naming the path on failure.
  void write_stl(const std::filesystem::path& path) const;
  void write_vtp(const std::filesystem::path& path) const;

  struct Impl;

 private:
  explicit Surface(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  friend Surface extract_surface(const Segmentation& segmentation);
  friend Surface read_surface(const std::filesystem::path& path);
};

// Throws Error(kInvalidData) when the segmentation is empty.
Surface extract_surface(const Segmentation& segmentation);
// Reads .stl or .vtp back (e.g. to measure a saved surface). Throws Error(kIo) or
// Error(kInvalidData) naming the path.
Surface read_surface(const std::filesystem::path& path);

// VTK XML image data (.vti, zlib): origin, spacing and direction kept. Atomic.
void write_volume_vti(const std::filesystem::path& path, const Volume8& volume);
// Requires one unsigned char component. Throws Error(kIo / kInvalidData) naming the path.
Volume8 read_volume_vti(const std::filesystem::path& path);

}  // namespace skinmap

#include "engine/volume/volume_writers.h"

#include <cstdio>
#include <string>

#include "engine/core/error.h"
#include "engine/core/file_util.h"

namespace skinmap {

void write_volume_nrrd(const std::filesystem::path& path, const Volume8& v) {
  const std::size_t n = static_cast<std::size_t>(v.dims[0]) * v.dims[1] * v.dims[2];
  if (v.voxels.size() != n)
    throw Error(ErrorKind::kInvalidArgument, "write NRRD", path.string(), "voxel count does not match dims");
  std::string header = "NRRD0004\n# SkinMap reconstructed ultrasound volume\ntype: uint8\ndimension: 3\n";
  char line[512];
  std::snprintf(line, sizeof line, "sizes: %d %d %d\n", v.dims[0], v.dims[1], v.dims[2]);
  header += line;
  // MetaImage's RAI/LPS-free world frame is written as "left-posterior-superior", which
  // is what 3D Slicer assumes for MetaImage too, so both files open at the same place.
  header += "space: left-posterior-superior\nspace directions:";
  for (int axis = 0; axis < 3; ++axis) {
    // TransformMatrix row-major: column `axis` is the direction of volume axis `axis`.
    std::snprintf(line, sizeof line, " (%.17g,%.17g,%.17g)", v.direction[0 + axis] * v.spacing[axis],
                  v.direction[3 + axis] * v.spacing[axis], v.direction[6 + axis] * v.spacing[axis]);
    header += line;
  }
  std::snprintf(line, sizeof line, "\nspace origin: (%.17g,%.17g,%.17g)\n", v.offset[0], v.offset[1], v.offset[2]);
  header += line;
  header += "kinds: domain domain domain\nencoding: raw\n\n";
  std::string bytes = header;
  bytes.append(reinterpret_cast<const char*>(v.voxels.data()), v.voxels.size());
  write_file_atomically(path, bytes);
}

void write_volume(const std::filesystem::path& path, const Volume8& volume) {
  const std::string ext = path.extension().string();
  if (ext == ".mha") {
    write_volume_mha(path, volume, true);
  } else if (ext == ".nrrd") {
    write_volume_nrrd(path, volume);
  } else {
    throw Error(ErrorKind::kInvalidArgument, "write volume", path.string(),
                "the file name must end in .mha or .nrrd (or use --vti for VTK)");
  }
}

}  // namespace skinmap

// Writing reconstructed volumes: MetaImage (.mha, the session format's volume.mha) and
// NRRD (.nrrd, opened directly by 3D Slicer). Both atomic: a reader sees the old file or
// the complete new one.
#pragma once

#include <filesystem>

#include "engine/io/metaimage.h"

namespace skinmap {

void write_volume_nrrd(const std::filesystem::path& path, const Volume8& volume);
// By extension: .mha (zlib-compressed) or .nrrd; throws Error(kInvalidArgument) otherwise.
void write_volume(const std::filesystem::path& path, const Volume8& volume);

}  // namespace skinmap

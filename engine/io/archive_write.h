// Packing a session folder into a .tar, .tar.gz or .zip bundle for upload.
#pragma once

#include <filesystem>

namespace skinmap {

enum class BundleArchiveFormat { kTar, kTarGz, kZip };

// The format named by a file name's extension (.tar, .tar.gz/.tgz, .zip); throws
// Error(kInvalidArgument) for anything else.
BundleArchiveFormat archive_format_for(const std::filesystem::path& archive);

// Writes every regular file under `session_dir` (names relative to it, sorted, so the
// same folder gives the same archive) into `archive`, streaming file by file. Symlinks
// and special files are refused. The archive appears atomically.
void write_bundle_archive(const std::filesystem::path& session_dir, const std::filesystem::path& archive,
                          BundleArchiveFormat format);

}  // namespace skinmap

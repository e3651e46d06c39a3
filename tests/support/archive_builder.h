// Builds .tar, .tar.gz and .zip files entry by entry, including hostile ones (absolute
// names, "..", links out of the tree, devices, duplicates) that ordinary tools refuse
// to write, so the extractor is tested against what an attacker could send.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace skinmap::testing {

enum class ArchiveFormat { kTar, kTarGz, kZip };

struct ArchiveEntry {
  enum class Type { kFile, kDirectory, kSymlink, kHardlink, kFifo };
  Type type = Type::kFile;
  std::string name;
  std::string content;      // file bytes
  std::string link_target;  // symlink or hard link target
  // When > 0, a file entry of this many zero bytes (content ignored) - a bomb payload.
  std::uint64_t zero_bytes = 0;
};

void write_archive(const std::filesystem::path& path, ArchiveFormat format,
                   const std::vector<ArchiveEntry>& entries);

// Every regular file under `dir` as an entry named relative to it, prefixed by `prefix`.
std::vector<ArchiveEntry> entries_from_directory(const std::filesystem::path& dir,
                                                 const std::string& prefix = "");

}  // namespace skinmap::testing

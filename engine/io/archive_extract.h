// Safe extraction of an untrusted .tar, .tar.gz or .zip session bundle.
//
// The archive is streamed entry by entry (never loaded whole) into a fresh directory.
// Every entry is checked before a byte of it is written: no absolute paths, no "..",
// no device files, no duplicate names, no symlink or hard link that leaves the bundle.
// Sizes are counted while inflating, because headers can lie. Links inside the bundle
// are materialised as copies, so nothing on disk ever points outside.
#pragma once

#include <cstdint>
#include <filesystem>

#include "engine/core/problems.h"
#include "engine/core/progress.h"
#include "engine/io/bundle_limits.h"

namespace skinmap {

struct ExtractionSummary {
  ProblemList problems;          // location: the archive's name, or "archive:ENTRY"
  std::uint64_t entries = 0;
  std::uint64_t bytes_written = 0;
  bool stopped_at_limit = false;  // extraction stopped early; the tree is incomplete
};

// True when the file's first bytes look like a tar, gzip or zip stream.
bool looks_like_archive(const std::filesystem::path& path);

// Extracts `archive` into `destination`, which must be an existing empty directory.
// Unsafe entries are skipped and reported; extraction goes on so that every problem is
// listed, except when a size or count limit is hit, which stops it.
ExtractionSummary extract_archive(const std::filesystem::path& archive,
                                  const std::filesystem::path& destination,
                                  const BundleLimits& limits, Progress& progress);

}  // namespace skinmap

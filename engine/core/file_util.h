// Whole-file reads with a size limit, and atomic writes.
//
// Atomic write: bytes go to a temporary file in the target's directory, are fsynced,
// then renamed over the target, so a reader (or a crash) sees the old file or the
// new one, never half of one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace skinmap {

// Reads a whole file; throws Error(kLimitExceeded) before reading when it is larger
// than max_bytes, Error(kIo) when it cannot be read.
std::string read_file_limited(const std::filesystem::path& path, std::uint64_t max_bytes);

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

// True when `path`, after resolving every symlink, lies inside `root` (also resolved).
// A path that does not exist is resolved as far as it exists.
bool resolves_inside(const std::filesystem::path& root, const std::filesystem::path& path);

// Checks a relative path taken from untrusted input (a bundle's JSON or an archive
// entry). Returns an empty string when it is safe, else why it is not: absolute,
// containing "..", a backslash, a NUL or a drive letter, or empty.
std::string unsafe_relative_path_reason(std::string_view path);

}  // namespace skinmap

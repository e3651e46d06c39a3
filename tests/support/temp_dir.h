// A scratch directory that is removed with everything in it when the object dies.
#pragma once

#include <filesystem>
#include <string>

namespace skinmap::testing {

class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "skinmap-test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::filesystem::path& relative) const { return path_ / relative; }

 private:
  std::filesystem::path path_;
};

// Writes `bytes` to `path`, creating parent directories.
void write_text_file(const std::filesystem::path& path, const std::string& bytes);
std::string read_text_file(const std::filesystem::path& path);

}  // namespace skinmap::testing

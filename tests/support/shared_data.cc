#include "tests/support/shared_data.h"

#include <cstdlib>

namespace skinmap::testing {

std::optional<std::filesystem::path> shared_dir() {
  const char* from_env = std::getenv("SKINMAP_SHARED_DIR");
  std::filesystem::path dir = from_env != nullptr && *from_env != '\0'
                                  ? std::filesystem::path(from_env)
                                  : std::filesystem::path(SKINMAP_SHARED_DIR_DEFAULT);
  std::error_code ec;
  if (!std::filesystem::is_directory(dir / "data", ec)) return std::nullopt;
  return dir;
}

std::optional<std::filesystem::path> shared_data(const std::filesystem::path& relative) {
  auto dir = shared_dir();
  if (!dir) return std::nullopt;
  std::filesystem::path path = *dir / "data" / relative;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  return path;
}

}  // namespace skinmap::testing

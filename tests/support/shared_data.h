// Locating ../shared/data for tests that read real data.
#pragma once

#include <filesystem>
#include <optional>

namespace skinmap::testing {

// The shared/ folder: $SKINMAP_SHARED_DIR if set, else the one beside the checkout.
// Empty when it does not exist (a user's fresh clone).
std::optional<std::filesystem::path> shared_dir();

// shared/data/<relative>, or empty when shared/ or that entry is missing.
std::optional<std::filesystem::path> shared_data(const std::filesystem::path& relative);

}  // namespace skinmap::testing

// Skips the current test, naming what is missing, when shared/data/<relative> is absent.
#define SKINMAP_REQUIRE_SHARED_DATA(var, relative)                                      \
  const auto var##_optional = ::skinmap::testing::shared_data(relative);                \
  if (!var##_optional) {                                                                \
    GTEST_SKIP() << "needs ../shared/data/" << (relative)                               \
                 << " (real data, absent in a fresh clone; set SKINMAP_SHARED_DIR)";   \
  }                                                                                     \
  const std::filesystem::path var = *var##_optional

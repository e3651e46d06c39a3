// Reads a YAML file (libyaml) into JSON, so tests can check api/openapi.yaml. Scalars
// stay strings; that is all the document checks need.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

namespace skinmap::testing {

// Throws std::runtime_error with libyaml's line and problem when the file is not YAML.
nlohmann::json read_yaml_as_json(const std::filesystem::path& path);

}  // namespace skinmap::testing

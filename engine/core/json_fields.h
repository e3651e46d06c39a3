// Typed, path-aware reading of JSON objects for validators.
//
// Each accessor returns std::nullopt (or nullptr) and records a Problem naming the
// JSON pointer and the expectation when a field is missing or has the wrong type or
// range, so one pass over a document reports every problem in it. A missing key is
// never silently read as 0.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/core/problems.h"

namespace skinmap {

enum class Presence { kRequired, kOptional };

// Appends one reference token to a JSON pointer, escaping '~' and '/' (RFC 6901).
std::string json_pointer_append(const std::string& pointer, const std::string& token);
std::string json_pointer_append(const std::string& pointer, std::size_t index);

// The name of a JSON value's type as a reader would say it: "a string", "an array".
std::string describe_json_type(const nlohmann::json& value);

class JsonFieldReader {
 public:
  // `object` must outlive the reader. When it is not an object, one problem is recorded
  // and every accessor returns nothing.
  JsonFieldReader(const nlohmann::json& object, std::string pointer, ProblemList& problems);

  bool valid() const { return object_ != nullptr; }
  const std::string& pointer() const { return pointer_; }
  std::string pointer_of(const std::string& key) const { return json_pointer_append(pointer_, key); }
  bool has(const std::string& key) const;

  std::optional<std::string> string(const std::string& key, Presence presence);
  std::optional<double> number(const std::string& key, Presence presence);
  // A number in [min, max] (inclusive).
  std::optional<double> number_in(const std::string& key, Presence presence, double min, double max);
  std::optional<std::int64_t> integer_in(const std::string& key, Presence presence,
                                         std::int64_t min, std::int64_t max);
  // An array of numbers; `expected_size` < 0 accepts any size.
  std::optional<std::vector<double>> numbers(const std::string& key, Presence presence,
                                             int expected_size = -1);
  const nlohmann::json* object(const std::string& key, Presence presence);
  const nlohmann::json* array(const std::string& key, Presence presence);

 private:
  const nlohmann::json* field(const std::string& key, Presence presence);

  const nlohmann::json* object_ = nullptr;
  std::string pointer_;
  ProblemList& problems_;
};

// Reads an array of numbers at `pointer`; records problems for each non-number element.
std::optional<std::vector<double>> read_number_array(const nlohmann::json& value,
                                                     const std::string& pointer,
                                                     int expected_size, ProblemList& problems);

}  // namespace skinmap

#include "engine/core/json_fields.h"

#include "engine/core/format.h"

#include <cmath>

namespace skinmap {
namespace {


}  // namespace

std::string json_pointer_append(const std::string& pointer, const std::string& token) {
  std::string escaped;
  for (char c : token) {
    if (c == '~') escaped += "~0";
    else if (c == '/') escaped += "~1";
    else escaped += c;
  }
  return pointer + "/" + escaped;
}

std::string json_pointer_append(const std::string& pointer, std::size_t index) {
  return pointer + "/" + std::to_string(index);
}

std::string describe_json_type(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::array: return "an array";
    case nlohmann::json::value_t::string: return "a string";
    case nlohmann::json::value_t::boolean: return "a boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float: return "a number";
    case nlohmann::json::value_t::binary: return "binary data";
    case nlohmann::json::value_t::discarded: return "invalid JSON";
  }
  return "an unknown value";
}

JsonFieldReader::JsonFieldReader(const nlohmann::json& object, std::string pointer,
                                 ProblemList& problems)
    : pointer_(std::move(pointer)), problems_(problems) {
  if (object.is_object()) {
    object_ = &object;
  } else {
    problems_.add(pointer_.empty() ? "/" : pointer_,
                  "expected an object, found " + describe_json_type(object));
  }
}

bool JsonFieldReader::has(const std::string& key) const {
  return object_ != nullptr && object_->contains(key);
}

const nlohmann::json* JsonFieldReader::field(const std::string& key, Presence presence) {
  if (object_ == nullptr) return nullptr;
  auto it = object_->find(key);
  if (it == object_->end()) {
    if (presence == Presence::kRequired) problems_.add(pointer_of(key), "required field is missing");
    return nullptr;
  }
  return &*it;
}

std::optional<std::string> JsonFieldReader::string(const std::string& key, Presence presence) {
  const nlohmann::json* value = field(key, presence);
  if (value == nullptr) return std::nullopt;
  if (!value->is_string()) {
    problems_.add(pointer_of(key), "expected a string, found " + describe_json_type(*value));
    return std::nullopt;
  }
  return value->get<std::string>();
}

std::optional<double> JsonFieldReader::number(const std::string& key, Presence presence) {
  const nlohmann::json* value = field(key, presence);
  if (value == nullptr) return std::nullopt;
  if (!value->is_number()) {
    problems_.add(pointer_of(key), "expected a number, found " + describe_json_type(*value));
    return std::nullopt;
  }
  const double number = value->get<double>();
  if (!std::isfinite(number)) {
    problems_.add(pointer_of(key), "expected a finite number");
    return std::nullopt;
  }
  return number;
}

std::optional<double> JsonFieldReader::number_in(const std::string& key, Presence presence,
                                                 double min, double max) {
  auto value = number(key, presence);
  if (value && (*value < min || *value > max)) {
    problems_.add(pointer_of(key), "expected a number in [" + format_number(min) + ", " +
                                       format_number(max) + "], found " + format_number(*value));
    return std::nullopt;
  }
  return value;
}

std::optional<std::int64_t> JsonFieldReader::integer_in(const std::string& key, Presence presence,
                                                        std::int64_t min, std::int64_t max) {
  const nlohmann::json* value = field(key, presence);
  if (value == nullptr) return std::nullopt;
  const bool integral = value->is_number_integer() ||
                        (value->is_number_float() && std::floor(value->get<double>()) == value->get<double>());
  if (!integral) {
    problems_.add(pointer_of(key), "expected an integer, found " +
                                       (value->is_number() ? value->dump() : describe_json_type(*value)));
    return std::nullopt;
  }
  const double as_double = value->get<double>();
  if (as_double < static_cast<double>(min) || as_double > static_cast<double>(max)) {
    problems_.add(pointer_of(key), "expected an integer in [" + std::to_string(min) + ", " +
                                       std::to_string(max) + "], found " + value->dump());
    return std::nullopt;
  }
  return static_cast<std::int64_t>(as_double);
}

std::optional<std::vector<double>> JsonFieldReader::numbers(const std::string& key,
                                                            Presence presence, int expected_size) {
  const nlohmann::json* value = field(key, presence);
  if (value == nullptr) return std::nullopt;
  return read_number_array(*value, pointer_of(key), expected_size, problems_);
}

const nlohmann::json* JsonFieldReader::object(const std::string& key, Presence presence) {
  const nlohmann::json* value = field(key, presence);
  if (value == nullptr) return nullptr;
  if (!value->is_object()) {
    problems_.add(pointer_of(key), "expected an object, found " + describe_json_type(*value));
    return nullptr;
  }
  return value;
}

const nlohmann::json* JsonFieldReader::array(const std::string& key, Presence presence) {
  const nlohmann::json* value = field(key, presence);
  if (value == nullptr) return nullptr;
  if (!value->is_array()) {
    problems_.add(pointer_of(key), "expected an array, found " + describe_json_type(*value));
    return nullptr;
  }
  return value;
}

std::optional<std::vector<double>> read_number_array(const nlohmann::json& value,
                                                     const std::string& pointer,
                                                     int expected_size, ProblemList& problems) {
  if (!value.is_array()) {
    problems.add(pointer, "expected an array of numbers, found " + describe_json_type(value));
    return std::nullopt;
  }
  if (expected_size >= 0 && value.size() != static_cast<std::size_t>(expected_size)) {
    problems.add(pointer, "expected " + std::to_string(expected_size) + " numbers, found " +
                              std::to_string(value.size()));
    return std::nullopt;
  }
  std::vector<double> numbers;
  numbers.reserve(value.size());
  bool ok = true;
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (!value[i].is_number() || !std::isfinite(value[i].get<double>())) {
      problems.add(json_pointer_append(pointer, i),
                   "expected a finite number, found " + describe_json_type(value[i]));
      ok = false;
    } else {
      numbers.push_back(value[i].get<double>());
    }
  }
  if (!ok) return std::nullopt;
  return numbers;
}

}  // namespace skinmap

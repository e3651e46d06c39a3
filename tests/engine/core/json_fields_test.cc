#include "engine/core/json_fields.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

using nlohmann::json;

TEST(JsonPointer, EscapesSlashAndTilde) {
  EXPECT_EQ(json_pointer_append("/a", "b/c~d"), "/a/b~1c~0d");
  EXPECT_EQ(json_pointer_append("/frames", std::size_t{3}), "/frames/3");
}

TEST(JsonFieldReader, ReportsEveryMissingOrMistypedFieldWithItsPointer) {
  const json doc = json::parse(R"({"width": "640", "K": [1, 2, "x"], "name": 5, "fine": 2.5})");
  ProblemList problems;
  JsonFieldReader reader(doc, "/camera", problems);
  EXPECT_FALSE(reader.integer_in("width", Presence::kRequired, 1, 100));
  EXPECT_FALSE(reader.integer_in("height", Presence::kRequired, 1, 100));
  EXPECT_FALSE(reader.numbers("K", Presence::kRequired, 3));
  EXPECT_FALSE(reader.string("name", Presence::kRequired));
  EXPECT_FALSE(reader.string("absent", Presence::kOptional));
  EXPECT_EQ(reader.number("fine", Presence::kRequired).value(), 2.5);
  ASSERT_EQ(problems.size(), 4u);
  EXPECT_EQ(problems.items()[0].to_string(), "/camera/width: expected an integer, found a string");
  EXPECT_EQ(problems.items()[1].to_string(), "/camera/height: required field is missing");
  EXPECT_EQ(problems.items()[2].to_string(), "/camera/K/2: expected a finite number, found a string");
  EXPECT_EQ(problems.items()[3].to_string(), "/camera/name: expected a string, found a number");
}

TEST(JsonFieldReader, ChecksRangesAndArraySizes) {
  const json doc = json::parse(R"({"w": 0, "s": 20.5, "v": [1, 2], "f": 3.5})");
  ProblemList problems;
  JsonFieldReader reader(doc, "", problems);
  EXPECT_FALSE(reader.integer_in("w", Presence::kRequired, 1, 10));
  EXPECT_FALSE(reader.number_in("s", Presence::kRequired, 0, 10));
  EXPECT_FALSE(reader.numbers("v", Presence::kRequired, 16));
  EXPECT_FALSE(reader.integer_in("f", Presence::kRequired, 0, 10));
  ASSERT_EQ(problems.size(), 4u);
  EXPECT_EQ(problems.items()[0].message, "expected an integer in [1, 10], found 0");
  EXPECT_EQ(problems.items()[1].message, "expected a number in [0, 10], found 20.5");
  EXPECT_EQ(problems.items()[2].message, "expected 16 numbers, found 2");
  EXPECT_EQ(problems.items()[3].message, "expected an integer, found 3.5");
}

TEST(JsonFieldReader, NonObjectIsOneProblemAndNothingElse) {
  const json doc = json::parse("[1, 2]");
  ProblemList problems;
  JsonFieldReader reader(doc, "/camera", problems);
  EXPECT_FALSE(reader.valid());
  EXPECT_FALSE(reader.number("x", Presence::kRequired));
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems.items()[0].to_string(), "/camera: expected an object, found an array");
}

}  // namespace
}  // namespace skinmap

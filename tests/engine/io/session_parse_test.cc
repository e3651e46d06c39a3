#include "engine/io/session_parse.h"

#include <gtest/gtest.h>

#include "tests/support/sample_session.h"

namespace skinmap {
namespace {

TEST(Iso8601, AcceptsTheSpecsFormsAndRejectsOthers) {
  EXPECT_TRUE(is_iso8601_timestamp("2026-12-13T10:00:00Z"));
  EXPECT_TRUE(is_iso8601_timestamp("2026-12-13T10:00:00.125+01:00"));
  EXPECT_FALSE(is_iso8601_timestamp("2026-13-13T10:00:00Z"));
  EXPECT_FALSE(is_iso8601_timestamp("2026-12-13 10:00:00"));
  EXPECT_FALSE(is_iso8601_timestamp("yesterday"));
}

TEST(ParseSession, RoundTripsThroughJson) {
  const Session original = testing::small_session_header();
  Session with_frames = original;
  with_frames.frames = {{0.0, "camera/a.png", "ultrasound/a.png"}, {0.5, "camera/b.png", "ultrasound/b.png"}};
  ProblemList problems;
  const auto parsed = parse_session(session_to_json(with_frames), {}, problems);
  ASSERT_TRUE(parsed) << problems.to_text();
  EXPECT_EQ(parsed->frames[1].ultrasound_file, "ultrasound/b.png");
  EXPECT_EQ(parsed->marker->size_mm, 3.0);
}

TEST(ParseSession, MissingMarkerMeansNoScaleAndIsNotAProblem) {
  Session s = testing::small_session_header();
  s.marker.reset();
  s.frames = {{0.0, "c.png", "u.png"}};
  ProblemList problems;
  const auto parsed = parse_session(session_to_json(s), {}, problems);
  ASSERT_TRUE(parsed) << problems.to_text();
  EXPECT_FALSE(parsed->marker);
}

TEST(ParseSession, FrameLimitIsEnforced) {
  Session s = testing::small_session_header();
  for (int i = 0; i < 11; ++i) s.frames.push_back({0.1 * i, "c.png", "u.png"});
  BundleLimits limits;
  limits.max_frames = 10;
  ProblemList problems;
  EXPECT_FALSE(parse_session(session_to_json(s), limits, problems));
  EXPECT_EQ(problems.to_text(), "session.json:/frames: has 11 frames, more than max_frames 10\n");
}

TEST(ParseSession, EmptyFramesIsAProblem) {
  ProblemList problems;
  EXPECT_FALSE(parse_session(session_to_json(testing::small_session_header()), {}, problems));
  EXPECT_EQ(problems.to_text(), "session.json:/frames: expected at least one frame\n");
}

TEST(ParseJsonText, NamesLineAndColumn) {
  ProblemList problems;
  EXPECT_FALSE(parse_json_text("{\"a\": 1,\n \"b\": }", "x.json", problems));
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems.items()[0].message.rfind("not valid JSON at line 2, column 7", 0), 0u)
      << problems.items()[0].message;
}

}  // namespace
}  // namespace skinmap

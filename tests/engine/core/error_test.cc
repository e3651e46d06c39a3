#include "engine/core/error.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

TEST(Error, MessageNamesWhatWhereAndWhy) {
  const Error e(ErrorKind::kInvalidData, "read session.json", "bundle.tar", "it is not JSON");
  EXPECT_STREQ(e.what(), "cannot read session.json (bundle.tar): it is not JSON");
  EXPECT_EQ(e.kind(), ErrorKind::kInvalidData);
  EXPECT_EQ(e.operation(), "read session.json");
  EXPECT_EQ(e.location(), "bundle.tar");
  EXPECT_EQ(e.reason(), "it is not JSON");
}

TEST(Error, EmptyLocationIsLeftOutOfTheMessage) {
  const Error e(ErrorKind::kCancelled, "continue", "", "cancellation was requested");
  EXPECT_STREQ(e.what(), "cannot continue: cancellation was requested");
}

TEST(Error, CheckInternalThrowsOnlyWhenTheInvariantFails) {
  EXPECT_NO_THROW(check_internal(true, "x", "y"));
  try {
    check_internal(false, "sort keyframes", "map.cc");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInternal);
    EXPECT_EQ(e.location(), "map.cc");
  }
}

}  // namespace
}  // namespace skinmap

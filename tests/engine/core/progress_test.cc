#include "engine/core/progress.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"

namespace skinmap {
namespace {

struct RecordingSink : ProgressSink {
  std::vector<ProgressUpdate> updates;
  int ends = 0;
  void on_progress(const ProgressUpdate& u) override { updates.push_back(u); }
  void on_stage_end(const ProgressUpdate& u) override {
    ++ends;
    updates.push_back(u);
  }
};

TEST(Progress, ReportsStageCountsAndEnd) {
  RecordingSink sink;
  Progress progress(&sink, nullptr);
  progress.begin("decode", 3);
  progress.advance();
  progress.advance(2);
  progress.end();
  ASSERT_EQ(sink.updates.size(), 4u);
  EXPECT_EQ(sink.updates[2].done, 3);
  EXPECT_EQ(sink.updates[3].stage, "decode");
  EXPECT_EQ(sink.ends, 1);
}

TEST(Progress, CancellationUnwindsWithTheStageName) {
  CancelToken cancel;
  Progress progress(nullptr, &cancel);
  progress.begin("compound", 10);
  EXPECT_NO_THROW(progress.check_cancelled());
  cancel.request_cancel();
  try {
    progress.check_cancelled();
    FAIL() << "expected cancellation";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kCancelled);
    EXPECT_NE(std::string(e.what()).find("compound"), std::string::npos);
  }
}

TEST(Progress, NoneReportsNowhereAndNeverCancels) {
  Progress& none = Progress::none();
  none.begin("x", 1);
  none.advance();
  EXPECT_FALSE(none.cancelled());
}

}  // namespace
}  // namespace skinmap

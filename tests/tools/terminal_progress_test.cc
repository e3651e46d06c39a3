#include "tools/skinmap/terminal_progress.h"

#include <gtest/gtest.h>
#include <unistd.h>

namespace skinmap::cli {
namespace {

TEST(TerminalProgress, BarShowsFractionAndCounts) {
  EXPECT_EQ(TerminalProgress::render_bar({"check frames", 21, 40}, 10), "check frames [=====>    ]  52% 21/40");
  EXPECT_EQ(TerminalProgress::render_bar({"check frames", 40, 40}, 4), "check frames [====] 100% 40/40");
  EXPECT_EQ(TerminalProgress::render_bar({"extract", 7, 0}, 10), "extract ... 7");
}

TEST(TerminalProgress, JsonWhenAskedAndQuietWhenNotATerminal) {
  EXPECT_EQ(choose_progress_style(true, false), ProgressStyle::kJsonLines);
  EXPECT_EQ(choose_progress_style(false, true), ProgressStyle::kNone);
  // Tests run with stderr redirected, as CI does.
  if (!::isatty(2)) {
    EXPECT_EQ(choose_progress_style(false, false), ProgressStyle::kNone);
  }
}

}  // namespace
}  // namespace skinmap::cli

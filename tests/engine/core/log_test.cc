#include "engine/core/log.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace skinmap {
namespace {

TEST(Log, RecordsReachTheSinkWithTypedFields) {
  std::vector<LogRecord> seen;
  LogSink previous = set_log_sink([&](const LogRecord& r) { seen.push_back(r); });
  const LogLevel previous_level = log_level();
  set_log_level(LogLevel::kInfo);
  log(LogLevel::kDebug, "dropped");
  log(LogLevel::kWarning, "bundle.extracted", {{"entries", 81}, {"bundle", "a.tar"}});
  set_log_sink(previous);
  set_log_level(previous_level);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(format_log_text(seen[0]), "warning: bundle.extracted entries=81 bundle=a.tar");
  const auto line = nlohmann::json::parse(format_log_json(seen[0]));
  EXPECT_EQ(line["event"], "bundle.extracted");
  EXPECT_EQ(line["entries"], 81);
  EXPECT_EQ(line["level"], "warning");
  EXPECT_TRUE(line["ts"].is_number());
}

}  // namespace
}  // namespace skinmap

// Structured logging: an event name plus key-value fields, written as one line.
//
// The engine logs through skinmap::log(); the program that hosts it picks the sink
// (human-readable text on stderr by default, JSON lines for services). Fields keep
// their types in JSON output so logs can be queried.
//
// Thread-safety: log() and set_log_sink() may be called from any thread.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace skinmap {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

const char* to_string(LogLevel level);

struct LogRecord {
  LogLevel level = LogLevel::kInfo;
  std::string event;  // what happened, short and stable: "bundle.extracted"
  std::vector<std::pair<std::string, nlohmann::json>> fields;
};

using LogSink = std::function<void(const LogRecord&)>;

// Replaces the process-wide sink; returns the previous one. An empty sink drops records.
LogSink set_log_sink(LogSink sink);
void set_log_level(LogLevel minimum);
LogLevel log_level();

void log(LogLevel level, std::string event,
         std::vector<std::pair<std::string, nlohmann::json>> fields = {});

// Formatting used by the built-in sinks (exposed for tests and custom sinks).
std::string format_log_text(const LogRecord& record);
std::string format_log_json(const LogRecord& record);

LogSink text_stderr_sink();
LogSink json_stderr_sink();

}  // namespace skinmap

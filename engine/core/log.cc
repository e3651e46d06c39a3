#include "engine/core/log.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>

#include <nlohmann/json.hpp>

namespace skinmap {
namespace {

std::mutex& sink_mutex() {
  static std::mutex mutex;
  return mutex;
}

LogSink& current_sink() {
  static LogSink sink = text_stderr_sink();
  return sink;
}

std::atomic<int>& minimum_level() {
  static std::atomic<int> level{static_cast<int>(LogLevel::kInfo)};
  return level;
}

}  // namespace

const char* to_string(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return "debug";
    case LogLevel::kInfo: return "info";
    case LogLevel::kWarning: return "warning";
    case LogLevel::kError: return "error";
  }
  return "info";
}

LogSink set_log_sink(LogSink sink) {
  std::lock_guard<std::mutex> lock(sink_mutex());
  std::swap(current_sink(), sink);
  return sink;
}

void set_log_level(LogLevel minimum) { minimum_level().store(static_cast<int>(minimum)); }

LogLevel log_level() { return static_cast<LogLevel>(minimum_level().load()); }

void log(LogLevel level, std::string event,
         std::vector<std::pair<std::string, nlohmann::json>> fields) {
  if (static_cast<int>(level) < minimum_level().load()) return;
  LogRecord record{level, std::move(event), std::move(fields)};
  std::lock_guard<std::mutex> lock(sink_mutex());
  if (current_sink()) current_sink()(record);
}

std::string format_log_text(const LogRecord& record) {
  std::string line = std::string(to_string(record.level)) + ": " + record.event;
  for (const auto& [key, value] : record.fields) {
    line += " " + key + "=" + (value.is_string() ? value.get<std::string>() : value.dump());
  }
  return line;
}

std::string format_log_json(const LogRecord& record) {
  nlohmann::json line;
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  line["ts"] = std::chrono::duration<double>(now).count();
  line["level"] = to_string(record.level);
  line["event"] = record.event;
  for (const auto& [key, value] : record.fields) line[key] = value;
  return line.dump();
}

LogSink text_stderr_sink() {
  return [](const LogRecord& record) {
    std::fprintf(stderr, "%s\n", format_log_text(record).c_str());
  };
}

LogSink json_stderr_sink() {
  return [](const LogRecord& record) {
    std::fprintf(stderr, "%s\n", format_log_json(record).c_str());
  };
}

}  // namespace skinmap

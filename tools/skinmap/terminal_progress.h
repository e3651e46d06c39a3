// Progress for people and for machines.
//
// On a terminal: a bar on stderr that appears only once a stage has run for a second
// (quick steps stay silent). With --json: one JSON line per update on stdout, at most
// ten per second per stage. Otherwise: nothing.
#pragma once

#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/core/progress.h"

namespace skinmap::cli {

enum class ProgressStyle { kNone, kBar, kJsonLines };

// The style for this process: JSON when asked, a bar when stderr is a terminal.
ProgressStyle choose_progress_style(bool json, bool quiet);

class TerminalProgress : public ProgressSink {
 public:
  explicit TerminalProgress(ProgressStyle style) : style_(style) {}
  ~TerminalProgress() override;

  void on_progress(const ProgressUpdate& update) override;
  void on_stage_end(const ProgressUpdate& update) override;

  // Renders a bar line such as "check frames [=====>    ]  52% 21/40"; exposed for tests.
  static std::string render_bar(const ProgressUpdate& update, int width);

 private:
  void clear_bar();

  ProgressStyle style_;
  std::string stage_;
  std::chrono::steady_clock::time_point stage_start_;
  std::chrono::steady_clock::time_point last_emit_;
  bool bar_visible_ = false;
};

// Prints the final result of a command: a JSON line {"type":"result",...} in JSON mode.
void print_json_line(const nlohmann::json& line);

}  // namespace skinmap::cli

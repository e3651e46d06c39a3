#include "tools/skinmap/terminal_progress.h"

#include <unistd.h>

#include <cstdio>

namespace skinmap::cli {
namespace {

using Clock = std::chrono::steady_clock;
constexpr auto kBarDelay = std::chrono::seconds(1);
constexpr auto kMinInterval = std::chrono::milliseconds(100);

}  // namespace

ProgressStyle choose_progress_style(bool json, bool quiet) {
  if (json) return ProgressStyle::kJsonLines;
  if (quiet || ::isatty(STDERR_FILENO) == 0) return ProgressStyle::kNone;
  return ProgressStyle::kBar;
}

TerminalProgress::~TerminalProgress() { clear_bar(); }

std::string TerminalProgress::render_bar(const ProgressUpdate& update, int width) {
  std::string line = update.stage + " ";
  if (update.total <= 0) return line + "... " + std::to_string(update.done);
  const double fraction = std::min(1.0, static_cast<double>(update.done) / static_cast<double>(update.total));
  const int filled = static_cast<int>(fraction * width);
  line += "[";
  for (int i = 0; i < width; ++i) line += i < filled ? '=' : (i == filled ? '>' : ' ');
  char tail[64];
  std::snprintf(tail, sizeof tail, "] %3d%% %lld/%lld", static_cast<int>(fraction * 100.0),
                static_cast<long long>(update.done), static_cast<long long>(update.total));
  return line + tail;
}

void TerminalProgress::clear_bar() {
  if (bar_visible_) {
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    bar_visible_ = false;
  }
}

void TerminalProgress::on_progress(const ProgressUpdate& update) {
  const auto now = Clock::now();
  if (update.stage != stage_) {
    clear_bar();
    stage_ = update.stage;
    stage_start_ = now;
    last_emit_ = Clock::time_point{};
  }
  if (style_ == ProgressStyle::kNone || now - last_emit_ < kMinInterval) return;
  if (style_ == ProgressStyle::kJsonLines) {
    print_json_line({{"type", "progress"}, {"stage", update.stage}, {"done", update.done}, {"total", update.total}});
    last_emit_ = now;
  } else if (now - stage_start_ >= kBarDelay) {
    std::fprintf(stderr, "\r\033[K%s", render_bar(update, 30).c_str());
    std::fflush(stderr);
    bar_visible_ = true;
    last_emit_ = now;
  }
}

void TerminalProgress::on_stage_end(const ProgressUpdate& update) {
  if (style_ == ProgressStyle::kJsonLines) {
    print_json_line({{"type", "progress"}, {"stage", update.stage}, {"done", update.done}, {"total", update.total},
                     {"finished", true}});
  }
  clear_bar();
  stage_.clear();
}

void print_json_line(const nlohmann::json& line) {
  std::fprintf(stdout, "%s\n", line.dump().c_str());
  std::fflush(stdout);
}

}  // namespace skinmap::cli

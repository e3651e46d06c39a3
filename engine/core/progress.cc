#include "engine/core/progress.h"

#include "engine/core/error.h"

namespace skinmap {

void Progress::begin(std::string stage, std::int64_t total) {
  current_ = ProgressUpdate{std::move(stage), 0, total};
  if (sink_ != nullptr) sink_->on_progress(current_);
}

void Progress::advance(std::int64_t by) {
  current_.done += by;
  if (sink_ != nullptr) sink_->on_progress(current_);
}

void Progress::end() {
  if (current_.total > 0) current_.done = current_.total;
  if (sink_ != nullptr) sink_->on_stage_end(current_);
}

void Progress::check_cancelled() const {
  if (cancelled()) {
    throw Error(ErrorKind::kCancelled, "continue " + (current_.stage.empty() ? std::string("the step") : current_.stage),
                "", "cancellation was requested");
  }
}

Progress& Progress::none() {
  // Reset on every call so no stage name leaks from one step into the next.
  thread_local Progress instance;
  instance = Progress();
  return instance;
}

}  // namespace skinmap

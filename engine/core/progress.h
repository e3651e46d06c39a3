// Progress reporting and cancellation for long-running engine steps.
//
// Every step that can take more than a moment takes a Progress&. The engine only
// reports; what is drawn (a terminal bar, JSON lines, a WebSocket message) is the
// caller's choice of ProgressSink. Cancellation is cooperative: a step calls
// Progress::check_cancelled() between units of work and unwinds with
// Error(kCancelled).
//
// Thread-safety: CancelToken may be set from any thread. A Progress object belongs to
// one step; its sink is called from that step's thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

namespace skinmap {

class CancelToken {
 public:
  void request_cancel() { cancelled_.store(true, std::memory_order_relaxed); }
  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed); }

 private:
  std::atomic<bool> cancelled_{false};
};

struct ProgressUpdate {
  std::string stage;     // short machine-friendly name: "validate", "decode frames"
  std::int64_t done = 0;
  std::int64_t total = 0;  // 0 when unknown
};

class ProgressSink {
 public:
  virtual ~ProgressSink() = default;
  virtual void on_progress(const ProgressUpdate& update) = 0;
  // Called once when a stage has finished (done == total).
  virtual void on_stage_end(const ProgressUpdate& update) { on_progress(update); }
};

// The handle engine code uses. Cheap to pass by reference; a default-constructed
// Progress reports nowhere and is never cancelled.
class Progress {
 public:
  Progress() = default;
  Progress(ProgressSink* sink, const CancelToken* cancel) : sink_(sink), cancel_(cancel) {}

  void begin(std::string stage, std::int64_t total);
  void advance(std::int64_t by = 1);
  void end();

  bool cancelled() const { return cancel_ != nullptr && cancel_->cancelled(); }
  // Throws Error(kCancelled) naming the current stage when cancellation was requested.
  void check_cancelled() const;

  // A Progress that reports nowhere, for callers that do not watch a step.
  static Progress& none();

 private:
  ProgressSink* sink_ = nullptr;
  const CancelToken* cancel_ = nullptr;
  ProgressUpdate current_;
};

}  // namespace skinmap

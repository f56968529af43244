// Progress on a terminal: a phase that has run for more than a second gets a line on stderr,
// rewritten in place; nothing at all when stderr is not a terminal or --quiet is given.
#pragma once

#include <chrono>
#include <string>

#include "meshfuse/common/progress.h"

namespace meshfuse::cli {

class TerminalProgress final : public ProgressSink {
 public:
  explicit TerminalProgress(bool enabled);
  ~TerminalProgress() override;
  void beginPhase(std::string_view name, uint64_t total) override;
  void advance(uint64_t done) override;
  void endPhase() override;
  // Shown instead of the percentage (e.g. "12/40 tiles, 1.2 M triangles/s, ETA 30 s").
  void setDetail(std::string detail) { detail_ = std::move(detail); }
  // A line of its own on stderr ("meshfuse: " + text), terminal or not; the bar is drawn again
  // below it at the next update.
  void note(const std::string& text);

 private:
  void draw(bool final);
  bool enabled_;
  std::string phase_, detail_;
  uint64_t total_ = 0, done_ = 0;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool drawn_ = false;
};

}  // namespace meshfuse::cli

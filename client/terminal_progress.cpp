#include "terminal_progress.h"

#include <unistd.h>

#include <cstdio>

#include "meshfuse/common/seconds.h"

namespace meshfuse::cli {

TerminalProgress::TerminalProgress(bool enabled) : enabled_(enabled && ::isatty(2)) {}

TerminalProgress::~TerminalProgress() {
  if (drawn_) std::fputc('\n', stderr);
}

void TerminalProgress::beginPhase(std::string_view name, uint64_t total) {
  phase_ = std::string(name);
  total_ = total;
  done_ = 0;
  detail_.clear();
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

void TerminalProgress::advance(uint64_t done) {
  done_ = done;
  const auto now = std::chrono::steady_clock::now();
  if (now - start_ > std::chrono::seconds(1) && now - last_draw_ > std::chrono::milliseconds(100)) {
    last_draw_ = now;
    draw(false);
  }
}

void TerminalProgress::endPhase() {
  if (std::chrono::steady_clock::now() - start_ > std::chrono::seconds(1)) draw(true);
}

void TerminalProgress::note(const std::string& text) {
  if (drawn_) std::fputs("\r\033[K", stderr);
  std::fprintf(stderr, "meshfuse: %s\n", text.c_str());
  std::fflush(stderr);
  drawn_ = false;
}

void TerminalProgress::draw(bool final) {
  if (!enabled_) return;
  const double secs = secondsSince(start_);
  if (!detail_.empty() && !final)
    std::fprintf(stderr, "\r\033[Kmeshfuse: %s %s (%.1f s)", phase_.c_str(), detail_.c_str(), secs);
  else if (total_ > 0 && !final)
    std::fprintf(stderr, "\r\033[Kmeshfuse: %s %3.0f%% (%.1f s)", phase_.c_str(),
                 100.0 * static_cast<double>(done_) / static_cast<double>(total_), secs);
  else
    std::fprintf(stderr, "\r\033[Kmeshfuse: %s %s (%.1f s)", phase_.c_str(), final ? "done" : "...",
                 secs);
  std::fflush(stderr);
  drawn_ = true;
}

}  // namespace meshfuse::cli

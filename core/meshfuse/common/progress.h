// How long-running core work reports progress and learns it should stop.
#pragma once

#include <cstdint>
#include <string_view>

namespace meshfuse {

class ProgressSink {
 public:
  virtual ~ProgressSink() = default;
  // A new phase starts ("read", "reduce", ...); `total` work units (0 if unknown).
  virtual void beginPhase(std::string_view name, uint64_t total) = 0;
  virtual void advance(uint64_t done) = 0;  // absolute units done in the current phase
  virtual void endPhase() = 0;
  virtual bool cancelled() const { return false; }
};

}  // namespace meshfuse

// engine::LoadGate, which bounds the triangles loaded by the tile runs fusing at once.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "meshfuse/engine/tile_fuser.h"

namespace meshfuse::engine {
namespace {

void waitUntil(const std::function<bool()>& done) {
  while (!done()) std::this_thread::yield();
}

TEST(LoadGate, RunsTogetherStayWithinTheBudgetAndOneOverItRunsAlone) {
  constexpr uint64_t kBudget = 10;
  LoadGate gate(kBudget);
  std::mutex m;
  uint64_t held = 0, running = 0, most = 0, most_running = 0, admitted = 0;
  bool broke = false;
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t)
    threads.emplace_back([&, t] {
      std::mt19937 rng(static_cast<unsigned>(t));
      for (int k = 0; k < 300; ++k) {
        const uint64_t n = 1 + rng() % 15;  // some over the budget
        const LoadGate::Pass pass = gate.admit(n);
        {
          std::lock_guard<std::mutex> lock(m);
          held += n;
          ++running;
          ++admitted;
          broke |= running > 1 && held > kBudget;
          most = std::max(most, held);
          most_running = std::max(most_running, running);
        }
        std::this_thread::yield();
        std::lock_guard<std::mutex> lock(m);
        held -= n;
        --running;
      }
    });
  for (std::thread& t : threads) t.join();
  EXPECT_FALSE(broke) << "runs admitted together held more than the budget";
  EXPECT_EQ(admitted, 8u * 300u);
  EXPECT_EQ(gate.peak(), most);
  EXPECT_LE(gate.peak(), 15u);
  EXPECT_GT(most_running, 1u);  // small runs did go together
}

TEST(LoadGate, FirstComeFirstServed) {
  LoadGate gate(10);
  std::atomic<bool> b_in{false}, c_in{false};
  auto a = std::make_unique<LoadGate::Pass>(gate.admit(8));
  std::thread b([&] {
    const LoadGate::Pass pass = gate.admit(5);  // 8 + 5 > 10: waits for a
    b_in = true;
  });
  waitUntil([&] { return gate.waits() == 1; });
  std::thread c([&] {
    const LoadGate::Pass pass = gate.admit(1);  // would fit beside a, but b came first
    c_in = true;
  });
  waitUntil([&] { return gate.waits() == 2; });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(b_in.load());
  EXPECT_FALSE(c_in.load()) << "a later run went past one waiting";
  a.reset();
  b.join();
  c.join();
  EXPECT_TRUE(b_in.load());
  EXPECT_TRUE(c_in.load());
  EXPECT_EQ(gate.peak(), 8u);  // b and c together hold 6
  EXPECT_EQ(gate.waits(), 2u);
}

TEST(LoadGate, BudgetZeroAdmitsEveryRun) {
  LoadGate gate(0);
  const LoadGate::Pass a = gate.admit(1000), b = gate.admit(2000);
  EXPECT_EQ(gate.peak(), 3000u);
  EXPECT_EQ(gate.waits(), 0u);
}

}  // namespace
}  // namespace meshfuse::engine

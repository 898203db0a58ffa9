// The engine's thread: steps the engine at the control rate on CLOCK_MONOTONIC deadlines, serialises the
// operator's requests with the steps, and hands out snapshots. The UI thread never waits on I/O: it only
// takes this lock for the time of a copy.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

#include "app/engine.h"

namespace aumer::app {

class EngineRunner {
 public:
  using StepHook = std::function<void(const EngineSnapshot&)>;
  // `after_step` runs on the engine thread after every step (the session log).
  EngineRunner(Engine& engine, double rate_hz, StepHook after_step = {});
  ~EngineRunner();
  void start();
  void stop();  // the last step commands zero and disables the motors

  // Runs `request` between two steps.
  template <class F>
  auto with(F&& request) {
    std::lock_guard<std::mutex> lock(mutex_);
    return request(engine_);
  }
  EngineSnapshot snapshot() const;
  std::uint64_t missed_deadlines() const { return missed_; }

 private:
  void run();
  Engine& engine_;
  std::uint64_t period_us_;
  StepHook after_step_;
  mutable std::mutex mutex_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> missed_{0};
  std::thread thread_;
};

}  // namespace aumer::app

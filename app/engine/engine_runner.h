// The loop around the engine: steps it at the control rate on a Clock, applies the operator's queued requests
// between steps, and publishes a snapshot after each step. Nothing else holds the engine: the UI, the session
// log and the experiment recorders read published snapshots (PX4's logger reads published messages), and
// requests are queued, so a slow disk, a slow window or a live viewer never delays a step. The same loop runs
// on its own thread against the monotonic clock (the console) or on the caller's thread against a simulated
// clock (`aumer sim`, `console --headless --clock sim`, the tests).
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "app/engine/clock.h"
#include "app/engine/engine.h"

namespace aumer::app {

class EngineRunner {
 public:
  using Request = std::function<void(Engine&)>;
  // Runs on the loop's thread after each step, with the snapshot just published; must be quick (it is part
  // of the step's budget): a recorder's sums, or a hand-off to a queue (the session log).
  using Observer = std::function<void(const EngineSnapshot&)>;
  // Runs on the caller's thread before each step of run_until, at the clock's time: false ends the run.
  using BeforeStep = std::function<bool(std::uint64_t now_us)>;

  EngineRunner(Engine& engine, Clock& clock, double rate_hz);
  ~EngineRunner();
  EngineRunner(const EngineRunner&) = delete;
  EngineRunner& operator=(const EngineRunner&) = delete;

  void add_observer(Observer observer) { observers_.push_back(std::move(observer)); }

  // The loop on its own thread until stop(); stop() ends with the engine's shutdown: zero speed, steps that
  // brake the wheels to rest (at most 3 s; no request is taken any more), then the motors off.
  void start();
  void stop();
  // The loop on this thread until `before_step` says false; then, unless `keep_going`, the same shutdown as
  // stop(). A test steps a simulated robot in pieces with keep_going.
  void run_until(const BeforeStep& before_step, bool keep_going = false);

  // Applied between two steps, in order, on the loop's thread.
  void post(Request request);
  // The last published snapshot (a copy; the engine is never locked).
  EngineSnapshot snapshot() const;
  // Events published after the one numbered `after` (0: all that are kept), with the number of the last.
  // Readers that look less often than the engine steps (a window at 30 Hz) miss none of the recent ones.
  std::vector<EngineEvent> events_since(std::uint64_t& after) const;
  std::uint64_t missed_deadlines() const { return missed_; }
  std::uint64_t period_us() const { return period_us_; }

 private:
  void publish();  // the engine's snapshot to readers and observers, then its events forgotten
  void cycle(std::uint64_t now_us);
  void shutdown();
  Engine& engine_;
  Clock& clock_;
  std::uint64_t period_us_;
  std::vector<Observer> observers_;
  mutable std::mutex requests_mutex_, published_mutex_;
  std::vector<Request> requests_;
  EngineSnapshot published_;
  std::deque<EngineEvent> recent_events_;  // the last kKeptEvents
  std::uint64_t events_published_ = 0;
  static constexpr std::size_t kKeptEvents = 256;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> missed_{0};
  bool shut_down_ = false;
  std::thread thread_;
};

}  // namespace aumer::app

// See engine_runner.h.
#include "app/engine_runner.h"

#include <ctime>

#include "firmware/host/pty_firmware.h"

namespace aumer::app {

EngineRunner::EngineRunner(Engine& engine, double rate_hz, StepHook after_step)
    : engine_(engine),
      period_us_(static_cast<std::uint64_t>(1e6 / rate_hz)),
      after_step_(std::move(after_step)) {}

EngineRunner::~EngineRunner() {
  stop();
}

void EngineRunner::start() {
  stop_ = false;
  thread_ = std::thread([this] { run(); });
}

void EngineRunner::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

EngineSnapshot EngineRunner::snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return engine_.snapshot();
}

void EngineRunner::run() {
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (!stop_) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      engine_.step(firmware::monotonic_us());
      if (after_step_) after_step_(engine_.snapshot());
    }
    next.tv_nsec += static_cast<long>(period_us_ * 1000);
    while (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (now.tv_sec > next.tv_sec || (now.tv_sec == next.tv_sec && now.tv_nsec > next.tv_nsec)) {
      ++missed_;  // late: start the next period from now rather than rushing to catch up
      next = now;
    } else {
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  engine_.shutdown(firmware::monotonic_us());
}

}  // namespace aumer::app

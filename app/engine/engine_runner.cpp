// See engine_runner.h.
#include "app/engine/engine_runner.h"

#include <time.h>

#include <algorithm>

namespace aumer::app {

std::uint64_t MonotonicClock::now_us() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::uint64_t(ts.tv_sec) * 1000000u + std::uint64_t(ts.tv_nsec) / 1000u;
}

void MonotonicClock::wait_until(std::uint64_t t_us) {
  timespec at{};
  at.tv_sec = static_cast<time_t>(t_us / 1000000u);
  at.tv_nsec = static_cast<long>((t_us % 1000000u) * 1000u);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr) != 0) {
  }
}

EngineRunner::EngineRunner(Engine& engine, Clock& clock, double rate_hz)
    : engine_(engine), clock_(clock), period_us_(static_cast<std::uint64_t>(1e6 / rate_hz)) {
  published_ = engine_.snapshot();
}

EngineRunner::~EngineRunner() {
  stop();
}

void EngineRunner::post(Request request) {
  std::lock_guard<std::mutex> lock(requests_mutex_);
  requests_.push_back(std::move(request));
}

EngineSnapshot EngineRunner::snapshot() const {
  std::lock_guard<std::mutex> lock(published_mutex_);
  return published_;
}

std::vector<EngineEvent> EngineRunner::events_since(std::uint64_t& after) const {
  std::lock_guard<std::mutex> lock(published_mutex_);
  const std::uint64_t first_kept = events_published_ - recent_events_.size();  // number of the oldest − 1
  std::vector<EngineEvent> events;
  for (std::uint64_t n = std::max(after, first_kept); n < events_published_; ++n)
    events.push_back(recent_events_[n - first_kept]);
  after = events_published_;
  return events;
}

void EngineRunner::cycle(std::uint64_t now_us) {
  std::vector<Request> requests;
  {
    std::lock_guard<std::mutex> lock(requests_mutex_);
    requests.swap(requests_);
  }
  for (Request& request : requests)
    request(engine_);
  engine_.step(now_us);
  publish();
}

void EngineRunner::publish() {
  const EngineSnapshot& s = engine_.snapshot();
  {
    // The only lock the step shares with readers, held for a copy. cv::Mat and the spline share or copy small
    // buffers; the frame's pixels are not copied.
    std::lock_guard<std::mutex> lock(published_mutex_);
    published_ = s;
    for (const EngineEvent& event : s.events) {
      recent_events_.push_back(event);
      ++events_published_;
    }
    while (recent_events_.size() > kKeptEvents)
      recent_events_.pop_front();
  }
  for (const Observer& observer : observers_)
    observer(s);
  engine_.clear_events();
}

void EngineRunner::start() {
  stop_ = false;
  shut_down_ = false;
  thread_ = std::thread([this] { run_until([this](std::uint64_t) { return !stop_.load(); }); });
}

void EngineRunner::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void EngineRunner::run_until(const BeforeStep& before_step, bool keep_going) {
  std::uint64_t next = clock_.now_us();
  while (true) {
    const std::uint64_t now = clock_.now_us();
    if (!before_step(now)) break;
    cycle(now);
    next += period_us_;
    if (clock_.real_time() && clock_.now_us() > next) {
      ++missed_;  // late: start the next period from now rather than rushing to catch up
      next = clock_.now_us();
    }
    clock_.wait_until(next);
  }
  if (!keep_going) shutdown();
}

void EngineRunner::shutdown() {
  if (shut_down_) return;
  shut_down_ = true;
  std::vector<Request> requests;
  {
    std::lock_guard<std::mutex> lock(requests_mutex_);
    requests.swap(requests_);
  }
  for (Request& request : requests)
    request(engine_);  // a Stop queued with the quit still counts
  // Zero speed, then steps (commanding zero; requests are no longer taken) until the wheels are seen at rest,
  // and only then the motors off: <E0> at once let them coast (Engine::begin_shutdown). At most
  // kShutdownBrakeUs: a robot braked in 0.55 s from 0.3 m/s (integrator tryout).
  constexpr std::uint64_t kShutdownBrakeUs = 3000000;
  std::uint64_t now = clock_.now_us();
  engine_.begin_shutdown(now);
  // The stop is published like a step's state, so the session log has its row and its event (closing the
  // window during autonomous driving logged nothing: the last rows read auto at 0.23 m/s).
  publish();
  const std::uint64_t deadline = now + kShutdownBrakeUs;
  std::uint64_t next = now;
  while (!engine_.shutdown_may_disable()) {
    next += period_us_;
    if (clock_.real_time() && clock_.now_us() > next) next = clock_.now_us();
    clock_.wait_until(next);
    now = clock_.now_us();
    if (now >= deadline) break;
    engine_.step(now);
    publish();
  }
  engine_.shutdown(clock_.now_us());
  publish();
}

}  // namespace aumer::app

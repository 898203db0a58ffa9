// Encoder counts that stay continuous across the hardware counter's wrap. Portable (no heap, no floating
// point); the MCU port feeds it the QEI's raw position register, and the host tests feed it by hand.
#pragma once

#include <cstdint>

namespace aumer::firmware {

// The QEI counts both edges of PhA in a free-running 32-bit register; PROTOCOL's counts are half of that.
// Halving the register read as int32 jumps by 2^31 counts when the register passes 2^31 (17.7 h one way at
// full speed: review), and the speed computed across that jump is a full-reverse kick for one period. So the
// register's increments (modulo 2^32, as the hardware wraps) accumulate in 64 bits, and the count is the
// floor of half of that, reported modulo 2^32 as PROTOCOL's signed 32-bit counter, which then wraps
// smoothly: every consumer takes differences modulo 2^32 (Board::control_step, the host's odometry).
// Call at least once every 2^31 edges (a control period holds about 2 200).
class EdgeCounter {
 public:
  explicit EdgeCounter(std::uint32_t edges_per_count) : edges_per_count_(edges_per_count) {}
  std::int32_t counts(std::uint32_t raw_edges) {
    edges_ += static_cast<std::int32_t>(raw_edges - last_raw_);  // the increment, modulo 2^32
    last_raw_ = raw_edges;
    const std::int64_t per = edges_per_count_;
    const std::int64_t floored = edges_ >= 0 ? edges_ / per : -((-edges_ - 1) / per) - 1;
    return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(floored)));
  }

 private:
  std::uint32_t edges_per_count_;
  std::uint32_t last_raw_ = 0;  // the register's power-up value
  std::int64_t edges_ = 0;
};

// The difference of two counter readings, modulo 2^32 (a signed subtraction would overflow at the wrap).
inline std::int32_t count_difference(std::int32_t now, std::int32_t before) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(now) - static_cast<std::uint32_t>(before));
}

}  // namespace aumer::firmware

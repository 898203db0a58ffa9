// Battery supervision for the host (thesis §3.2.4's power monitoring module): voltage and state from the
// motor board's V telemetry, a low-battery warning, and whether autonomous driving may start.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "hal/motor_board.h"

namespace aumer::hal {

struct PowerStatus {
  bool known = false;  // telemetry has arrived and is fresh
  double voltage_v = 0.0;
  char state = '?';        // F full, H half, L low, E empty (below 11.3 V)
  double fraction = 0.0;   // 0–1 for a bar: 11.3 V empty … 12.6 V full
  bool warning = false;    // L or E
  bool may_drive = false;  // not E, and known
  std::uint64_t stamp_us = 0;
  std::string describe() const;
};

class PowerMonitor {
 public:
  explicit PowerMonitor(const MotorBoard& board, std::uint64_t stale_after_us = 1000000)
      : board_(board), stale_after_us_(stale_after_us) {}
  PowerStatus status(std::uint64_t now_us) const;

 private:
  const MotorBoard& board_;
  std::uint64_t stale_after_us_;
};

}  // namespace aumer::hal

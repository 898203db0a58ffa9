// Battery supervision; see power_monitor.h.
#include "hal/power_monitor.h"

#include <algorithm>
#include <cstdio>

namespace aumer::hal {

std::string PowerStatus::describe() const {
  if (!known) return "battery: no telemetry";
  char text[80];
  const char* name = state == 'F'   ? "full"
                     : state == 'H' ? "half"
                     : state == 'L' ? "low"
                     : state == 'E' ? "EMPTY"
                                    : "?";
  std::snprintf(text, sizeof text, "battery %.2f V (%s)%s", voltage_v, name, warning ? " - recharge" : "");
  return text;
}

PowerStatus PowerMonitor::status(std::uint64_t now_us) const {
  PowerStatus s;
  const auto telemetry = board_.latest();
  if (!telemetry || now_us - telemetry->stamp_us > stale_after_us_) return s;
  s.known = true;
  s.stamp_us = telemetry->stamp_us;
  s.voltage_v = telemetry->battery_mv * 1e-3;
  s.state = telemetry->battery_state;
  s.fraction = std::clamp((s.voltage_v - 11.3) / (12.6 - 11.3), 0.0, 1.0);
  s.warning = s.state == 'L' || s.state == 'E';
  s.may_drive = s.state != 'E';
  return s;
}

}  // namespace aumer::hal

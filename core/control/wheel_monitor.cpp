// See wheel_monitor.h.
#include "core/control/wheel_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace aumer::control {

bool WheelFollowMonitor::Wheel::update(const WheelFollowSettings& s, double alpha, double dt_s,
                                       double command, double measured) {
  const bool reversed = command * command_radps < 0.0;  // a new direction starts a new hold
  command_radps += alpha * (command - command_radps);
  measured_radps += alpha * (measured - measured_radps);
  held_s = std::abs(command) >= s.min_command_radps && !reversed ? held_s + dt_s : 0.0;
  if (held_s < s.hold_s || std::abs(command_radps) < s.min_command_radps) return false;
  // The measured average in the command's direction: an oscillation about zero averages to nothing.
  const double along = measured_radps * (command_radps > 0 ? 1.0 : -1.0);
  return along < s.min_fraction * std::abs(command_radps);
}

std::string WheelFollowMonitor::update(double dt_s, double command_left_radps, double command_right_radps,
                                       double measured_left_radps, double measured_right_radps,
                                       bool drivers_on) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return {};
  if (dt_s > settings_.max_gap_s) {
    reset();
    return {};
  }
  const double alpha = 1.0 - std::exp(-dt_s / settings_.average_s);
  const bool left = left_.update(settings_, alpha, dt_s, command_left_radps, measured_left_radps);
  const bool right = right_.update(settings_, alpha, dt_s, command_right_radps, measured_right_radps);
  // Told to stop and turning on, not slowing: the brake from full speed takes about a second with aumer's
  // gains, and the averages another two; the thesis' gains slow a wheel for seconds (review: 2.5 to 0.64
  // rad/s over the 3 s, reported as turning), so a wheel is judged only once it has not slowed by a tenth
  // over a second, as the firmware's own stop check does (firmware/README.md).
  const bool told_to_stop = drivers_on && command_left_radps == 0.0 && command_right_radps == 0.0;
  stopped_held_s_ = told_to_stop ? stopped_held_s_ + dt_s : 0.0;
  if (!told_to_stop) {
    since_speed_check_s_ = 0.0;
    not_slowing_ = false;
    speed_at_check_radps_[0] = speed_at_check_radps_[1] = 0.0;
  } else if ((since_speed_check_s_ += dt_s) >= 1.0) {
    const double now_radps[2] = {std::abs(left_.measured_radps), std::abs(right_.measured_radps)};
    not_slowing_ = false;
    for (int w = 0; w < 2; ++w) {
      not_slowing_ |=
          now_radps[w] >= settings_.min_command_radps && now_radps[w] >= 0.9 * speed_at_check_radps_[w];
      speed_at_check_radps_[w] = now_radps[w];
    }
    since_speed_check_s_ = 0.0;
  }
  const bool turning = std::max(std::abs(left_.measured_radps), std::abs(right_.measured_radps)) >=
                       settings_.min_command_radps;
  said_uncommanded_ = false;
  if (stopped_held_s_ >= settings_.hold_s && turning && not_slowing_) {
    if (uncommanded_) return {};  // said once an episode
    uncommanded_ = uncommanded_seen_ = said_uncommanded_ = true;
    char text[360];
    std::snprintf(
        text, sizeof text,
        "the wheels turn with no command: left %+.2f rad/s, right %+.2f (%.0f s averages), both told "
        "to stop %.0f s ago (the board not acting on the commands, or a motor driver stuck on): the "
        "console cannot stop them; cut the motor power",
        left_.measured_radps, right_.measured_radps, settings_.average_s, stopped_held_s_);
    return text;
  }
  if (!told_to_stop || !turning) uncommanded_ = false;
  if (!left && !right) {
    failing_ = false;
    return {};
  }
  if (failing_) return {};  // said once an episode
  failing_ = true;
  char text[360];
  std::snprintf(text, sizeof text,
                "the wheels do not follow their commands: left %+.2f rad/s for %+.2f, right %+.2f for %+.2f "
                "(%.0f s averages), commanded for %.0f s (a wheel blocked, or its encoder unplugged or wired "
                "the other way round: the board cuts the drive after a second of it, until told to stop; "
                "the motor controller's gains; or the board not acting on the commands)",
                left_.measured_radps, left_.command_radps, right_.measured_radps, right_.command_radps,
                settings_.average_s, std::max(left_.held_s, right_.held_s));
  return text;
}

void WheelFollowMonitor::reset() {
  left_ = {};
  right_ = {};
  failing_ = false;
  stopped_held_s_ = since_speed_check_s_ = 0.0;
  speed_at_check_radps_[0] = speed_at_check_radps_[1] = 0.0;
  uncommanded_ = not_slowing_ = said_uncommanded_ = false;  // uncommanded_seen_ stays: the session had it
}

}  // namespace aumer::control

// Do the wheels follow their commands? The navigator's safe reactions (§6.2.3) watch the pose and the
// battery; nothing watched the wheels. A blocked wheel, or motor gains that make the speed loop oscillate (Kc
// 255, Ki 0: the robot rocked on the spot for 25 s while the console said "tracking", operator tryout), leave
// the measured speed far from the command for seconds. This says so, once an episode, from the commanded and
// the measured wheel speeds alone.
#pragma once

#include <string>

namespace aumer::control {

struct WheelFollowSettings {
  double average_s = 1.0;          // time constant of the running averages of command and measurement
  double hold_s = 3.0;             // the command must have stood this long before a verdict
  double min_command_radps = 0.5;  // smaller commands are not judged (the wheel's own friction band)
  // Measured, in the command's direction, below this fraction of the command: not following. The thesis'
  // gains (Kc 2, Ki 1) reach a third of a slow reverse after full speed forward by the time the hold ends
  // (review: 0.33–0.37, 0.30 with 100 ms of telemetry latency); a blocked wheel reads 0, Kc 255 / Ki 0 about
  // 0.08.
  double min_fraction = 0.2;
  // A longer gap between samples (the link's silence, 500 ms) starts everything again: the board's watchdog
  // stopped the wheels while the host could not hear it, so the first sample after it, at rest, says nothing
  // of the wheels (it would count as the whole gap of not following).
  double max_gap_s = 0.5;
};

class WheelFollowMonitor {
 public:
  explicit WheelFollowMonitor(const WheelFollowSettings& settings = {}) : settings_(settings) {}
  // One telemetry sample: the wheel commands in force and the wheels' measured speeds (rad/s, each wheel's
  // own sign), dt_s since the last. Returns a description the first time the wheels fail to follow in an
  // episode, empty otherwise; an episode ends when a wheel's command drops below the threshold or the wheels
  // follow again, or at a gap of over max_gap_s (nothing is judged on its sample).
  // And the other way round, when `drivers_on` (not a robot pushed by hand with its motors off): both wheels
  // told to stop for hold_s and one still turning faster than min_command_radps on average, and not slower by
  // a tenth than a second before, is said once an episode (said_uncommanded() then), and uncommanded() holds
  // from then on (integrator tryout: a board that ignored <S> turned its
  // wheels at 1 rad/s for 10 s under a zero command, and nothing said so).
  std::string update(double dt_s, double command_left_radps, double command_right_radps,
                     double measured_left_radps, double measured_right_radps, bool drivers_on = true);
  bool failing() const { return failing_; }
  // The wheels turned with no command at some time (reset() keeps it: the session had it).
  bool uncommanded() const { return uncommanded_seen_; }
  // What the last update() said was that (not a failure to follow).
  bool said_uncommanded() const { return said_uncommanded_; }
  void reset();

 private:
  struct Wheel {
    double command_radps = 0.0, measured_radps = 0.0;  // running averages
    double held_s = 0.0;  // how long its command has stood above the threshold, in one direction
    bool update(const WheelFollowSettings& s, double alpha, double dt_s, double command, double measured);
  };
  WheelFollowSettings settings_;
  Wheel left_, right_;
  bool failing_ = false;
  double stopped_held_s_ = 0.0;  // how long both wheels have been told to stop, with the drivers on
  double since_speed_check_s_ = 0.0, speed_at_check_radps_[2] = {0.0, 0.0};  // once a second while told so
  bool not_slowing_ = false;  // at the last check, a wheel turning and not a tenth slower than the one before
  bool uncommanded_ = false, uncommanded_seen_ = false, said_uncommanded_ = false;
};

}  // namespace aumer::control

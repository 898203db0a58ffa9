// What the console window shows, as plain functions of what it is given: console_window.cpp draws them, and
// tests/console_test.cpp checks them without a window (the window's library is not the tests').
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "app/console/overlay.h"

namespace aumer::app {

// The mouse drive's turn slider reads as a person turns: dragged right, it turns right, as the gamepad's
// stick and the Right arrow do. Its value is the turn to the right, the negated yaw rate (the drive lease's
// omega is counter-clockwise positive, a left turn); an operator tryout dragged it right and turned left.
inline double omega_from_turn_right_radps(double turn_right_radps) {
  // What the slider reads as "straight" (under 0.005 rad/s) is straight (review: a small turn was sent).
  return std::abs(turn_right_radps) < 0.005 ? 0.0 : -turn_right_radps;
}

// The slider's own text: the direction in words and the rate without a sign to decode ("left 0.50 rad/s").
// No '%' in it: ImGui takes the text as the slider's format.
inline std::string turn_slider_text(double turn_right_radps) {
  const double shown = readout(turn_right_radps, 2);
  if (shown == 0.0) return "straight";
  char text[32];
  std::snprintf(text, sizeof text, "%s %.2f rad/s", shown > 0 ? "right" : "left", std::abs(shown));
  return text;
}

// Start and STOP on a row `row_px` wide. Side by side when STOP keeps its whole label and is no narrower than
// Start; else each on a line of its own, the whole row wide. At 800 × 600 STOP got what Start's fixed 96 px
// left, "STOP (Esc" in 67 px (operator tryout).
struct StartStopLayout {
  bool same_line = true;
  float start_px = 0, stop_px = 0;  // 0: the rest of the row
};
inline StartStopLayout start_stop_layout(float row_px, float start_label_px, float stop_label_px,
                                         float frame_padding_px, float spacing_px) {
  const float start_px = std::max(96.0f, start_label_px + 2 * frame_padding_px);
  const float stop_min_px = std::max(start_px, stop_label_px + 2 * frame_padding_px);
  if (start_px + spacing_px + stop_min_px <= row_px) return {true, start_px, 0};
  return {false, 0, 0};
}

// The notice after an event at `event_s`. Events within half a second of the one shown join it, newest first
// (operator tryout: "motor board link back" hid the simultaneous "autonomous: stopped: the motor board
// restarted"), up to 600 characters; the same event as the newest shown is said once (two Stops typed into a
// spinner read "stop: stopped by the operator; stop: stopped by the operator", operator tryout).
inline std::string joined_notice(const std::string& notice, double notice_s, const std::string& event,
                                 double event_s) {
  const bool again = notice.compare(0, event.size(), event) == 0 &&
                     (notice.size() == event.size() || notice.compare(event.size(), 2, "; ") == 0);
  if (again && event_s - notice_s < 0.5) return notice;
  if (!notice.empty() && event_s - notice_s < 0.5 && notice.size() < 600) return event + "; " + notice;
  return event;
}

// The map's pose readout. Before the first fix the pose is dead reckoning from wherever the robot was set
// down: no numbers, which would read as a measured pose (tryout: "x +0.000 m y 0.00 m" with the camera
// missing). Both coordinates to the millimetre (y was to the centimetre beside x's millimetre).
inline std::string pose_readout(bool pose_known, double x_m, double y_m, double heading_deg) {
  if (!pose_known) return "pose: no fix yet";
  char text[96];
  std::snprintf(text, sizeof text, "x %+.3f m  y %+.3f m  heading %+.2f deg", readout(x_m, 3),
                readout(y_m, 3), readout(heading_deg, 2));
  return text;
}

// A pose held with nothing behind it: no odometry (the motor board's link is not up) and no vision pose taken
// for over a second. The filter's pose then stands still whatever the robot does (tryout: the firmware killed
// with the camera down, the robot drawn as a fix and the plots adding fresh samples of the frozen pose).
inline bool pose_is_stale(bool pose_known, bool odometry_up, double vision_age_s) {
  return pose_known && !odometry_up && !(vision_age_s <= 1.0);
}

// Under the v/ω readout while driving by hand: a drive asked for beyond a wheel's top speed is scaled down
// along the same curve (control::wheel_command, §4.2.1), and only the readout said so (operator tryout: the
// sliders' 0.26 m/s at 0.8 rad/s drove at 0.16 m/s). Empty when nothing is scaled, or nothing is driven at
// all (an ignored input says why on its own).
inline std::string manual_scaling_note(bool manual, double asked_v_mps, double asked_omega_radps,
                                       double cmd_v_mps, double cmd_omega_radps) {
  if (!manual || (cmd_v_mps == 0.0 && cmd_omega_radps == 0.0)) return "";
  const double asked = std::abs(asked_v_mps) > 1e-6 ? asked_v_mps : asked_omega_radps;
  const double driven = std::abs(asked_v_mps) > 1e-6 ? cmd_v_mps : cmd_omega_radps;
  if (std::abs(asked) < 0.02) return "";  // rounding to whole mrad/s alone scales a creep by a few per cent
  const double fraction = driven / asked;
  if (!(fraction < 0.99)) return "";
  char text[120];
  std::snprintf(text, sizeof text, "slowed to %.0f %%: a wheel at top speed", 100 * fraction);
  return text;
}

// The map's footer: what the drawn pose rests on. Before a first fix without odometry either, nothing is
// reckoned at all (tryout: "dead reckoning only" with the motor board's link down).
inline const char* map_footer(bool pose_known, bool odometry_up, double vision_age_s) {
  if (!pose_known)
    return odometry_up ? "NO FIX: dead reckoning only (amber outline)"
                       : "NO FIX and no odometry (link down): the pose is not tracked";
  if (pose_is_stale(pose_known, odometry_up, vision_age_s))
    return "POSE HELD: no odometry (link down) and no vision (hollow)";
  return "wheel: zoom   drag: pan";
}

// A refusal is shown whole: what to do comes at its end ("...: turn back towards the line first"), and a cut
// at three lines hid it in a tooltip (operator tryout). A press not taken is one ("Start not taken: ...;
// click Start again"), and the status bar shows it red (review: cut to "Start...", it read as a Start).
inline bool notice_is_refusal(const std::string& notice) {
  return notice.find("refused") != std::string::npos || notice.find("not taken") != std::string::npos;
}

}  // namespace aumer::app

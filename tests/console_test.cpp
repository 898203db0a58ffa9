// The console's rules, driven as an operator would but without a window: the engine loop, the simulated
// robot on the simulated clock (and once on the real one, through the pseudo-terminal), the drive lease.
#include <gtest/gtest.h>

#include <functional>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include "app/console/console_controller.h"
#include "app/console/console_window.h"
#include "app/console/drive_lease.h"
#include "app/console/input_trickle.h"
#include "app/console/overlay.h"
#include "app/engine/engine.h"
#include "app/engine/engine_runner.h"
#include "app/engine/robot.h"
#include "core/control/drive_command.h"
#include "core/model/kinematics.h"
#include "firmware/host/pty_firmware.h"
#include "firmware/protocol.h"

namespace aumer::app {
namespace {

using namespace std::chrono_literals;

// Hand-checked: 0.2 m/s on a 0.5 m radius turns at 0.4 rad/s.
TEST(Readout, ARobotAtRestReadsPlusZeroNotMinusZero) {
  char text[32];
  std::snprintf(text, sizeof text, "%+.2f", aumer::app::readout(-0.004, 2));
  EXPECT_STREQ(text, "+0.00");
  std::snprintf(text, sizeof text, "%+.3f", aumer::app::readout(-0.0004, 3));
  EXPECT_STREQ(text, "+0.000");
  std::snprintf(text, sizeof text, "%+.2f", aumer::app::readout(-0.006, 2));
  EXPECT_STREQ(text, "-0.01") << "a value that shows keeps its sign";
  EXPECT_TRUE(std::isnan(aumer::app::readout(NAN, 2))) << "no value stays no value";
}

TEST(Overlay, WritesDegreeAndPlusMinusSignsTheHersheyFontCannotDraw) {
  // GIVEN a reason with "°" and "±" (UTF-8), which OpenCV's Hershey fonts drew as "??"
  const vision::CameraIntrinsics camera;
  const cv::Mat gray(camera.height, camera.width, CV_8U, cv::Scalar(128));
  vision::PoseEstimate with_signs, spelled_out, as_before;
  with_signs.error = "elevation of 17.8\u00b0, spacing 0.91 m \u00b1 15 %";
  spelled_out.error = "elevation of 17.8 deg, spacing 0.91 m +/- 15 %";
  as_before.error = "elevation of 17.8??, spacing 0.91 m ?? 15 %";
  // WHEN the overlay draws each
  const cv::Mat drawn = draw_estimate_overlay(gray, {camera, 0.0}, with_signs);
  // THEN the signs are spelled out, not question marks
  EXPECT_EQ(cv::norm(drawn, draw_estimate_overlay(gray, {camera, 0.0}, spelled_out), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(drawn, draw_estimate_overlay(gray, {camera, 0.0}, as_before), cv::NORM_INF), 0.0);
}

// An operator tryout found the hypothetical points' arrows (above the frame at the rig's elevation) under the
// status text at the top edge.
TEST(Overlay, StatusTextLeavesTheOffImageArrowsAtTheTopEdgeInView) {
  // GIVEN an accepted pose whose hypothetical points lie above the image, as they do on the rig
  const vision::CameraIntrinsics camera;
  const cv::Mat gray(camera.height, camera.width, CV_8U, cv::Scalar(128));
  vision::PoseEstimate estimate;
  estimate.ok = true;
  estimate.left.line = Eigen::Vector3d(1, 0, 0.2);
  estimate.right.line = Eigen::Vector3d(1, 0, -0.2);
  estimate.hypothetical_left_px = {0.3 * camera.width, -80};
  estimate.hypothetical_right_px = {0.7 * camera.width, -80};
  estimate.vp_px = {camera.cx, 3.0 * camera.height};
  // WHEN the overlay draws it
  const cv::Mat drawn = draw_estimate_overlay(gray, {camera, 0.0}, estimate, true);
  // THEN the arrows' orange (BGR 0,140,255) and the text's green (0,255,0) share no row
  int arrow_rows = 0, text_rows = 0, shared_rows = 0;
  for (int y = 0; y < drawn.rows; ++y) {
    bool arrow = false, text = false;
    for (int x = 0; x < drawn.cols; ++x) {
      const cv::Vec3b p = drawn.at<cv::Vec3b>(y, x);
      arrow |= p[2] > 230 && p[1] > 110 && p[1] < 170 && p[0] < 40;
      text |= p[1] > 230 && p[0] < 40 && p[2] < 40;
    }
    arrow_rows += arrow;
    text_rows += text;
    shared_rows += arrow && text;
  }
  EXPECT_GT(arrow_rows, 0);
  EXPECT_GT(text_rows, 0);
  EXPECT_EQ(shared_rows, 0);
}

// Rows holding the overlay's red status text, as runs of consecutive rows: {first row, height}.
std::vector<std::pair<int, int>> red_text_bands(const cv::Mat& drawn) {
  std::vector<std::pair<int, int>> bands;
  for (int y = 0; y < drawn.rows; ++y) {
    bool red = false;
    for (int x = 0; x < drawn.cols && !red; ++x) {
      const cv::Vec3b p = drawn.at<cv::Vec3b>(y, x);
      red = p[2] > 200 && p[1] < 60 && p[0] < 60;
    }
    if (!red) continue;
    if (!bands.empty() && bands.back().first + bands.back().second == y)
      ++bands.back().second;
    else
      bands.push_back({y, 1});
  }
  return bands;
}

// An operator tryout could not read a refusal's reason on the video: shrunk onto one line of a 320 px image.
TEST(Overlay, WritesALongReasonOnTwoLinesAtTheBottomRatherThanShrinkingIt) {
  // GIVEN a refusal with a long reason, and one with a short reason
  const vision::CameraIntrinsics camera;
  const cv::Mat gray(camera.height, camera.width, CV_8U, cv::Scalar(128));
  vision::PoseEstimate long_reason, short_reason;
  long_reason.error =
      "no runner pair: the nearest steep line to the first meets the ceiling 1.44 m from it, not 0.91 m "
      "\u00b1 "
      "15 % (confidence 0.00)";
  short_reason.error = "no camera frame";
  // WHEN the overlay draws them
  const auto long_bands = red_text_bands(draw_estimate_overlay(gray, {camera, 0.0}, long_reason));
  const auto short_bands = red_text_bands(draw_estimate_overlay(gray, {camera, 0.0}, short_reason));
  // THEN the short one is one line, the long one two lines of the same height, both in the bottom fifth
  ASSERT_EQ(short_bands.size(), 1u);
  ASSERT_EQ(long_bands.size(), 2u);
  for (const auto& [first, height] : long_bands) {
    EXPECT_GE(height, short_bands[0].second - 1) << "not shrunk";
    EXPECT_GT(first, camera.height * 4 / 5);
    EXPECT_LT(first + height, camera.height);
  }
}

// Operator tryout: the turn slider dragged right turned the robot left (its value was omega,
// counter-clockwise positive). Its value is now the turn to the right, and its text names the direction in
// words.
TEST(ConsoleWindowRules, TheTurnSliderReadsAsAPersonTurns) {
  EXPECT_LT(omega_from_turn_right_radps(0.5), 0.0) << "right on the slider: clockwise, as the Right arrow";
  EXPECT_GT(omega_from_turn_right_radps(-0.5), 0.0);
  EXPECT_EQ(turn_slider_text(0.5), "right 0.50 rad/s");
  EXPECT_EQ(turn_slider_text(-0.25), "left 0.25 rad/s");
  EXPECT_EQ(turn_slider_text(-0.004), "straight") << "no 'left 0.00' for a knob at rest";
  EXPECT_EQ(omega_from_turn_right_radps(-0.004), 0.0) << "and what reads straight drives straight";
  EXPECT_EQ(turn_slider_text(1.0).find('%'), std::string::npos) << "the text is the slider's format";
}

// Operator tryout at 800 × 600: STOP got what Start's 96 px left of a 180 px column, "STOP (Esc" in 67 px.
// Widths from the console's font (ProggyClean, 7 px a character) and ImGui's default style.
TEST(ConsoleWindowRules, StopIsNeverClippedNorNarrowerThanStart) {
  const float start_label_px = 7 * 10, stop_label_px = 7 * 17, padding_px = 4, spacing_px = 8;
  // 1280 × 800: a 298 px column holds both on one line, STOP taking the rest (wider than Start)
  const StartStopLayout wide = start_stop_layout(298, start_label_px, stop_label_px, padding_px, spacing_px);
  EXPECT_TRUE(wide.same_line);
  EXPECT_GE(298 - wide.start_px - spacing_px, stop_label_px + 2 * padding_px);
  EXPECT_GE(298 - wide.start_px - spacing_px, wide.start_px);
  // 800 × 600: a 171 px column; each gets a line of its own, the whole width
  const StartStopLayout narrow =
      start_stop_layout(171, start_label_px, stop_label_px, padding_px, spacing_px);
  EXPECT_FALSE(narrow.same_line);
  // Just wide enough for STOP's label beside Start: side by side; a pixel less: stacked
  const float both_px = 96 + spacing_px + stop_label_px + 2 * padding_px;
  EXPECT_TRUE(start_stop_layout(both_px, start_label_px, stop_label_px, padding_px, spacing_px).same_line);
  EXPECT_FALSE(
      start_stop_layout(both_px - 1, start_label_px, stop_label_px, padding_px, spacing_px).same_line);
  // A Start label longer than 96 px widens Start, and STOP must still be as wide
  const StartStopLayout long_start = start_stop_layout(260, 7 * 20, 7 * 5, padding_px, spacing_px);
  EXPECT_FALSE(long_start.same_line) << "STOP would be narrower than Start";
}

// Operator tryout: with the camera missing from the start, the map read "x +0.000 m  y 0.00 m heading +0.00
// deg", a pose nothing measured, and y had a digit fewer than x.
TEST(ConsoleWindowRules, APoseWithoutAFixShowsNoNumbersAndBothCoordinatesReadAlike) {
  EXPECT_EQ(pose_readout(false, 0.0, 0.0, 0.0), "pose: no fix yet");
  EXPECT_EQ(pose_readout(false, 0.1234, 2.5, 30.0).find_first_of("0123456789"), std::string::npos);
  EXPECT_EQ(pose_readout(true, 0.1234, 2.5, -0.004), "x +0.123 m  y +2.500 m  heading +0.00 deg");
  EXPECT_EQ(pose_readout(true, -0.0004, -12.3456, 45.0), "x +0.000 m  y -12.346 m  heading +45.00 deg");
}

// Operator tryout: the firmware killed with the camera down, the robot was still drawn as a fix and the plots
// took fresh samples of the frozen pose. A pose is held (drawn hollow, not plotted) when neither odometry nor
// vision has fed it for over a second; either one alone keeps it live.
TEST(ConsoleWindowRules, APoseWithNeitherOdometryNorVisionIsHeldNotLive) {
  EXPECT_TRUE(pose_is_stale(true, false, 1.5));
  EXPECT_TRUE(pose_is_stale(true, false, INFINITY)) << "no frame ever taken";
  EXPECT_FALSE(pose_is_stale(true, false, 0.5)) << "vision alone feeds it";
  EXPECT_FALSE(pose_is_stale(true, true, 30.0)) << "odometry alone carries it";
  EXPECT_FALSE(pose_is_stale(false, false, INFINITY)) << "no fix: that state is said on its own";
}

// Operator tryout: with the motor board's link down and no fix yet, the map said "dead reckoning only",
// and nothing was reckoned. The footer says what the drawn pose rests on.
TEST(ConsoleWindowRules, TheMapFooterSaysWhatThePoseRestsOn) {
  EXPECT_STREQ(map_footer(false, true, INFINITY), "NO FIX: dead reckoning only (amber outline)");
  EXPECT_STREQ(map_footer(false, false, INFINITY),
               "NO FIX and no odometry (link down): the pose is not tracked");
  EXPECT_STREQ(map_footer(true, false, 1.5), "POSE HELD: no odometry (link down) and no vision (hollow)");
  EXPECT_STREQ(map_footer(true, false, 0.5), "wheel: zoom   drag: pan") << "vision alone feeds it";
  EXPECT_STREQ(map_footer(true, true, 30.0), "wheel: zoom   drag: pan") << "odometry alone carries it";
}

// Operator tryout: the sliders' 0.26 m/s at 0.8 rad/s drove at 0.16 m/s (a wheel at its top speed, the curve
// kept), and only the v/omega readout said so.
TEST(ConsoleWindowRules, ADriveScaledToTheWheelsTopSpeedSaysSo) {
  const control::WheelCommand wheels =
      control::wheel_command(model::DriveGeometry{}, 0.26, 0.8, protocol::kMaxSpeedRefMradps);
  EXPECT_NEAR(wheels.v_mps, 0.16, 0.005) << "the engine's own scaling";
  EXPECT_EQ(manual_scaling_note(true, 0.26, 0.8, wheels.v_mps, wheels.omega_radps),
            "slowed to 61 %: a wheel at top speed");
  EXPECT_EQ(manual_scaling_note(true, 0.0, 2.0, 0.0, 1.5), "slowed to 75 %: a wheel at top speed")
      << "turning on the spot";
  EXPECT_EQ(manual_scaling_note(true, 0.2, 0.0, 0.2, 0.0), "") << "driven as asked";
  EXPECT_EQ(manual_scaling_note(true, 0.2, 0.0, 0.0, 0.0), "") << "ignored: said on its own";
  EXPECT_EQ(manual_scaling_note(false, 0.0, 0.0, 0.3, 0.1), "") << "autonomous";
}

// Operator tryout: a refused Start was cut at three lines just before its remedy ("...: the runners are out
// of vie..."). A refusal is shown whole; other notices may be cut.
TEST(ConsoleWindowRules, EventsTogetherJoinNewestFirstAndTheSameOneTwiceIsSaidOnce) {
  EXPECT_EQ(app::joined_notice("", -1, "a", 1.0), "a");
  EXPECT_EQ(app::joined_notice("a", 1.0, "b", 1.2), "b; a");
  EXPECT_EQ(app::joined_notice("a", 1.0, "b", 1.6), "b") << "half a second later: a new notice";
  const std::string stop = "stop: stopped by the operator";
  EXPECT_EQ(app::joined_notice(stop, 1.0, stop, 1.1), stop) << "two Stops, one notice";
  EXPECT_EQ(app::joined_notice(stop + "; gains set", 1.0, stop, 1.1), stop + "; gains set");
  EXPECT_EQ(app::joined_notice("b; " + stop, 1.0, stop, 1.1), stop + "; b; " + stop)
      << "a repeat of an older one is news again";
  EXPECT_EQ(app::joined_notice(stop + "ped", 1.0, stop, 1.1), stop + "; " + stop + "ped")
      << "a longer event that begins alike is another";
  EXPECT_EQ(app::joined_notice(stop, 1.0, stop, 2.0), stop) << "again later: said anew (its age restarts)";
}

TEST(ConsoleWindowRules, ARefusalIsShownWhole) {
  EXPECT_TRUE(
      notice_is_refusal("autonomous: Start refused: no fresh pose, heading by odometry +40.5°, "
                        "beyond ±20°: the runners are out of view; turn back towards the "
                        "line first"));
  EXPECT_TRUE(notice_is_refusal("motor board link back; autonomous: Start refused: motor board link down"))
      << "joined with an event of the same half second";
  EXPECT_TRUE(notice_is_refusal("tension 0.1 m refused: it must be from 1.0 to 5.0 m"));
  EXPECT_TRUE(notice_is_refusal("Start not taken: a Stop came after its press; click Start again"));
  EXPECT_FALSE(notice_is_refusal("window lost focus: manual driving released"));
}

TEST(DriveLease, ArrowsGiveSpeedAndTurnAtTheSetRadius) {
  DriveLease lease(0.5, 0.2, 0.5);
  lease.key(DriveKey::kForward, true, 1000);
  lease.key(DriveKey::kLeft, true, 1000);
  const ManualRequest r = lease.request(2000);
  EXPECT_TRUE(r.active);
  EXPECT_DOUBLE_EQ(r.v_mps, 0.2);
  EXPECT_DOUBLE_EQ(r.omega_radps, 0.4);  // left: counter-clockwise positive
  lease.key(DriveKey::kLeft, false, 3000);
  lease.key(DriveKey::kRight, true, 3000);
  EXPECT_DOUBLE_EQ(lease.request(3000).omega_radps, -0.4);
}

TEST(DriveLease, KeyUpFocusLossAndSilenceStop) {
  DriveLease lease(0.5, 0.2, 0.5);
  lease.key(DriveKey::kForward, true, 1'000'000);
  EXPECT_TRUE(lease.request(1'400'000).active);
  EXPECT_FALSE(lease.request(1'600'000).active) << "a lost key-up: no event for 0.5 s stops";
  lease.key(DriveKey::kForward, true, 2'000'000);  // auto-repeat renews
  lease.key(DriveKey::kForward, false, 2'010'000);
  EXPECT_FALSE(lease.request(2'020'000).active) << "key-up stops at once";
  lease.key(DriveKey::kForward, true, 3'000'000);
  EXPECT_TRUE(lease.release_all()) << "it released a held key (the console says so)";
  EXPECT_FALSE(lease.request(3'000'001).active) << "focus loss stops at once";
  EXPECT_FALSE(lease.release_all()) << "nothing held: nothing to say";
  lease.pointer(true, 0.1, 0.0, 4'000'000);
  EXPECT_TRUE(lease.release_all());
  lease.gamepad({true, true, 0.5, 0.0}, 5'000'000);
  EXPECT_FALSE(lease.release_all()) << "the gamepad is polled again next frame: nothing to say of it";
}

// Operator tryout: over x11vnc (which turns X's auto-repeat off while a viewer is connected) a held arrow
// drove 1.5 s and stopped without a word: held with no key event for a second, it stops as a lost key-up,
// once a hold, and says so; a new press drives again.
TEST(DriveLease, AnArrowHeldASecondWithoutKeyEventsStopsAndSaysSoOnce) {
  DriveLease lease(0.5, 0.2, 0.5);
  lease.key(DriveKey::kForward, true, 1'000'000);
  const bool up_held[4] = {true, false, false, false};
  std::uint64_t t = 1'000'000;
  using Cut = DriveLease::HoldCut;
  int cuts = 0;
  for (; t <= 3'000'000; t += 33'000) {
    lease.keys_held(up_held, t);
    const Cut cut = lease.take_hold_cut();
    cuts += cut != Cut::kNone;
    // said as it stops, not before (review: it was said half a second before the lease ran out)
    EXPECT_EQ(lease.request(t).active, cuts == 0) << t;
    if (cut != Cut::kNone) {
      EXPECT_EQ(cut, Cut::kNoEvents);
    }
  }
  EXPECT_EQ(cuts, 1) << "said once a hold";
  lease.key(DriveKey::kForward, true, t);  // pressed again
  EXPECT_TRUE(lease.request(t).active);
  for (std::uint64_t end = t + 1'600'000; t <= end; t += 33'000) {
    lease.keys_held(up_held, t);
    cuts += lease.take_hold_cut() != Cut::kNone;
  }
  EXPECT_EQ(cuts, 2) << "a new hold is said again";
  // Up held, Left tapped (pressed and let go): X repeats only the key pressed last, so Up sends nothing more,
  // and the notice says why.
  lease.key(DriveKey::kForward, true, t);
  lease.key(DriveKey::kLeft, true, t + 200'000);
  lease.key(DriveKey::kLeft, false, t + 400'000);
  Cut orphaned = Cut::kNone;
  for (std::uint64_t end = t + 2'500'000; t <= end; t += 33'000) {
    lease.keys_held(up_held, t);
    if (const Cut cut = lease.take_hold_cut(); cut != Cut::kNone) orphaned = cut;
  }
  EXPECT_EQ(orphaned, Cut::kOrphaned);
}

// An arrow already down when the window gets the focus (pressed elsewhere, or held through a focus loss):
// its events do not drive, auto-repeats and releases alike (a remote desktop sends auto-repeat as
// release/press pairs); the keyboard's own state, up for 150 ms, gives it back.
// Operator tryout: a VNC viewer that dropped while holding HOLD TO DRIVE left x11vnc holding the button, and
// the robot drove on for 13 s. A held button sends no events: held still 3 s it stops, and stays stopped
// (moving the pointer after does not restart it) until let go and pressed again; movement keeps it going.
TEST(DriveLease, ThePointerDriveHeldStillStopsAfterThreeSecondsUntilPressedAgain) {
  DriveLease lease(0.5, 0.2, 0.5);
  std::uint64_t t = 1'000'000;
  const auto hold_for = [&](std::uint64_t us, bool moving) {  // UI frames of 33 ms
    for (const std::uint64_t end = t + us; t < end; t += 33'000) {
      if (moving) lease.pointer_moved(t);
      lease.pointer(true, 0.2, 0.0, t);
    }
  };
  hold_for(2'900'000, false);
  EXPECT_TRUE(lease.request(t).active) << "held still under 3 s: it drives";
  EXPECT_FALSE(lease.take_pointer_held_still());
  hold_for(200'000, false);
  EXPECT_FALSE(lease.request(t).active) << "held still past 3 s: stopped";
  EXPECT_TRUE(lease.take_pointer_held_still()) << "once, for the notice";
  EXPECT_FALSE(lease.take_pointer_held_still());
  EXPECT_FALSE(lease.request(t).released) << "still held: not a release";
  hold_for(1'000'000, true);
  EXPECT_FALSE(lease.request(t).active) << "moving it now does not restart it";
  lease.pointer(false, 0.2, 0.0, t);
  t += 33'000;
  // Pressed again, and moved now and then (a hand on the mouse): it drives on past 3 s.
  for (int second = 0; second < 10; ++second) {
    hold_for(900'000, false);
    hold_for(100'000, true);
  }
  EXPECT_TRUE(lease.request(t).active) << "10 s with the pointer moving now and then";
  EXPECT_FALSE(lease.take_pointer_held_still());
  // A focus loss it is held through is no new press (review: a script's pointer-hold with a focus-lost every
  // 2.5 s drove 10 s): it drives again only once let go and pressed again.
  lease.release_all();
  hold_for(100'000, false);
  EXPECT_FALSE(lease.request(t).active) << "held through a focus loss: not a new press";
  lease.pointer(false, 0.2, 0.0, t);
  hold_for(100'000, false);
  EXPECT_TRUE(lease.request(t).active) << "let go and pressed again";
}

TEST(DriveLease, AnArrowHeldBeforeTheFocusCameDrivesOnlyOnceReleasedAndPressedAgain) {
  DriveLease lease(0.5, 0.2, 0.5);
  const bool up_down[4] = {true, false, false, false}, none[4] = {false, false, false, false};
  EXPECT_EQ(lease.block_until_released(up_down), 0) << "Up is named";
  lease.key(DriveKey::kForward, true, 1'000'000);  // X's auto-repeat, now into this window
  EXPECT_FALSE(lease.request(1'010'000).active);
  lease.key(DriveKey::kForward, false, 1'020'000);  // a remote desktop's auto-repeat: release, then press
  lease.key(DriveKey::kForward, true, 1'020'001);
  EXPECT_FALSE(lease.request(1'030'000).active) << "a release event alone does not free it";
  lease.key(DriveKey::kLeft, true, 1'040'000);  // another arrow, pressed here: it drives
  EXPECT_TRUE(lease.request(1'050'000).active);
  EXPECT_EQ(lease.request(1'050'000).v_mps, 0.0) << "Left alone, not Up";
  lease.key(DriveKey::kLeft, false, 1'060'000);
  // The keyboard says Up is up: 100 ms is not enough (a repeat's gap), 150 ms is
  lease.keys_physically_down(none, 1'100'000);
  lease.keys_physically_down(none, 1'200'000);
  EXPECT_TRUE(lease.any_blocked());
  lease.keys_physically_down(up_down, 1'220'000);  // down again: the count starts over
  lease.keys_physically_down(none, 1'300'000);
  lease.keys_physically_down(none, 1'420'000);
  EXPECT_TRUE(lease.any_blocked());
  lease.keys_physically_down(none, 1'450'000);
  EXPECT_FALSE(lease.any_blocked());
  lease.key(DriveKey::kForward, true, 1'500'000);  // pressed again
  EXPECT_DOUBLE_EQ(lease.request(1'510'000).v_mps, 0.2);
  EXPECT_EQ(lease.block_until_released(none), -1) << "nothing held: nothing to say";
}

// Operator tryout: STOP clicked with Up held, and the robot drove on with the next auto-repeat. Stop wins
// over what is held, until it is let go: keys, the pointer drive, the gamepad's dead-man button.
TEST(DriveLease, AStopHoldsUntilWhatWasHeldIsLetGo) {
  DriveLease lease(0.5, 0.2, 0.5);
  const bool up_down[4] = {true, false, false, false}, none[4] = {false, false, false, false};
  lease.key(DriveKey::kForward, true, 1'000'000);
  ASSERT_TRUE(lease.request(1'010'000).active);
  EXPECT_TRUE(lease.stop_latch());
  lease.key(DriveKey::kForward, true, 1'033'000);  // the auto-repeat goes on
  lease.keys_held(up_down, 1'040'000);
  EXPECT_FALSE(lease.request(1'050'000).active);
  lease.keys_physically_down(up_down, 1'100'000);
  lease.keys_physically_down(none, 1'200'000);  // let go
  lease.keys_physically_down(none, 1'400'000);
  EXPECT_FALSE(lease.any_blocked());
  lease.key(DriveKey::kForward, true, 1'500'000);  // pressed again: drives
  EXPECT_TRUE(lease.request(1'510'000).active);
  // The pointer drive held through a Stop drives again only after a release
  lease.release_all();
  lease.pointer(true, 0.2, 0.0, 2'000'000);
  ASSERT_TRUE(lease.request(2'010'000).active);
  lease.stop_latch();
  lease.pointer(true, 0.2, 0.0, 2'050'000);
  EXPECT_FALSE(lease.request(2'060'000).active);
  lease.stop_latch();  // a second Stop keeps it held (review: it freed the latch)
  lease.pointer(true, 0.2, 0.0, 2'070'000);
  EXPECT_FALSE(lease.request(2'080'000).active);
  lease.pointer(false, 0.2, 0.0, 2'100'000);
  lease.pointer(true, 0.2, 0.0, 2'150'000);
  EXPECT_TRUE(lease.request(2'160'000).active);
  // So does the gamepad's dead-man button
  lease.pointer(false, 0.0, 0.0, 2'200'000);
  GamepadSample pad{true, true, 1.0, 0.0};
  lease.gamepad(pad, 3'000'000);
  ASSERT_TRUE(lease.request(3'000'000).active);
  lease.stop_latch();
  lease.gamepad(pad, 3'050'000);
  EXPECT_FALSE(lease.request(3'050'000).active);
  lease.stop_latch();
  lease.gamepad(pad, 3'070'000);
  EXPECT_FALSE(lease.request(3'070'000).active) << "a second Stop keeps it held";
  pad.enable_held = false;
  lease.gamepad(pad, 3'100'000);
  pad.enable_held = true;
  lease.gamepad(pad, 3'150'000);
  EXPECT_TRUE(lease.request(3'150'000).active);
}

// Frames worked out by hand from the rule (input_trickle.h) for the operator tryout's sequence, all arriving
// between two frames: a click on the Kc field, Ctrl+A, "41", Enter (it applied 1: ImGui 1.86 took the 4 in
// the frame that selected all, before the selection). Ctrl+A must select in a frame before the 4 is typed,
// and Enter come after both characters; the digits' own keys travel with their text.
TEST(InputTrickle, ClickCtrlATypeAndEnterArriveAFrameAtATimeInOrder) {
  using K = UiInputEvent::Kind;
  constexpr int kPress = 1, kRelease = 0, kCtrl = 341, kA = 65, k4 = 52, k1 = 49, kEnter = 257;
  InputTrickle trickle;
  const auto key = [&](int code, int action, int mods = 0) {
    trickle.push({K::kKey, code, 0, action, mods, 0});
  };
  const auto text = [&](unsigned c) { trickle.push({K::kChar, 0, 0, 0, 0, c}); };
  trickle.push({K::kMouseButton, 0, 0, kPress, 0, 0});
  trickle.push({K::kMouseButton, 0, 0, kRelease, 0, 0});
  constexpr int kModControl = 2;  // GLFW_MOD_CONTROL: A comes with Ctrl held
  key(kCtrl, kPress), key(kA, kPress, kModControl), key(kA, kRelease, kModControl), key(kCtrl, kRelease);
  key(k4, kPress), text('4'), key(k4, kRelease);
  key(k1, kPress), text('1'), key(k1, kRelease);
  key(kEnter, kPress), key(kEnter, kRelease);
  std::vector<std::string> frames;
  while (!trickle.empty()) {
    std::string frame;
    trickle.feed_frame([&](const UiInputEvent& e) {
      if (!frame.empty()) frame += ' ';
      if (e.kind == K::kChar)
        frame += "'" + std::string(1, char(e.codepoint)) + "'";
      else if (e.kind == K::kMouseButton)
        frame += e.action == kPress ? "click" : "unclick";
      else
        frame += std::string(e.code == kCtrl    ? "Ctrl"
                             : e.code == kEnter ? "Enter"
                                                : std::string(1, char(e.code))) +
                 (e.action == kPress ? "v" : "^");
    });
    frames.push_back(frame);
    ASSERT_LT(frames.size(), 20u) << "the queue does not drain";
  }
  const std::vector<std::string> expected = {"click",         "unclick Ctrlv Av", "A^ Ctrl^ 4v",
                                             "'4' 4^ 1v '1'", "1^ Enterv",        "Enter^"};
  EXPECT_EQ(frames, expected);
}

// Auto-repeat is no change of state (one frame takes many repeats); typed text alone shares a frame; a focus
// change ends its frame.
TEST(InputTrickle, RepeatsAndTextShareAFrameAndAFocusChangeEndsOne) {
  using K = UiInputEvent::Kind;
  constexpr int kPress = 1, kRepeat = 2, kRight = 262;
  InputTrickle trickle;
  trickle.push({K::kKey, kRight, 0, kPress, 0, 0});
  for (int i = 0; i < 5; ++i)
    trickle.push({K::kKey, kRight, 0, kRepeat, 0, 0});
  int delivered = 0;
  trickle.feed_frame([&](const UiInputEvent&) { ++delivered; });
  EXPECT_EQ(delivered, 6);
  for (unsigned c : {'0', '.', '2', '5'})
    trickle.push({K::kChar, 0, 0, 0, 0, c});
  trickle.push({K::kFocus, 0, 0, 0, 0, 0});
  trickle.push({K::kChar, 0, 0, 0, 0, '7'});
  delivered = 0;
  trickle.feed_frame([&](const UiInputEvent&) { ++delivered; });
  EXPECT_EQ(delivered, 5) << "four characters and the focus loss, then the frame ends";
  EXPECT_EQ(trickle.size(), 1u);
}

// Review: a wheel notch right after a press on STOP was handed to ImGui at once, so the press landed on the
// scrolled panel (Start) and its release started autonomous driving again. The wheel goes through the trickle
// and never shares a frame with a button change, either way round.
TEST(InputTrickle, AWheelNotchNeverSharesAFrameWithAButtonChange) {
  using K = UiInputEvent::Kind;
  constexpr int kPress = 1, kRelease = 0, kLeft = 0;
  InputTrickle trickle;
  trickle.push({K::kMouseButton, kLeft, 0, kPress, 0, 0, 435, 479});
  trickle.push({K::kScroll, 0, 0, 0, 0, 0, 0, 1});
  trickle.push({K::kMouseButton, kLeft, 0, kRelease, 0, 0, 435, 479});
  trickle.push({K::kScroll, 0, 0, 0, 0, 0, 0, -1});
  trickle.push({K::kScroll, 0, 0, 0, 0, 0, 0, -1});
  std::vector<std::vector<K>> frames;
  while (!trickle.empty()) {
    frames.emplace_back();
    trickle.feed_frame([&](const UiInputEvent& e) { frames.back().push_back(e.kind); });
  }
  const std::vector<std::vector<K>> expected = {
      {K::kMouseButton}, {K::kScroll}, {K::kMouseButton}, {K::kScroll, K::kScroll}};
  EXPECT_EQ(frames, expected) << "the press, the notch, the release, then the two notches together";
}

// Reviews: the engine frees an input held through a fault only on a release, which the lease reports. Not for
// a release/press repeat pair split across two UI frames (a remote desktop's auto-repeat), not while a text
// field holds the keyboard with an arrow down, and not for the gamepad's dead-man button held meanwhile.
TEST(DriveLease, AReleaseIsNothingHeldFor150Ms) {
  DriveLease lease(0.5, 0.2, 0.5);
  const bool up_down[4] = {true, false, false, false}, none[4] = {false, false, false, false};
  EXPECT_TRUE(lease.request(1'000'000).released) << "nothing held yet";
  lease.key(DriveKey::kForward, true, 1'000'000);
  EXPECT_FALSE(lease.request(1'010'000).released);
  lease.key(DriveKey::kForward, false, 1'040'000);  // a repeat pair's release, its press in the next frame
  EXPECT_FALSE(lease.request(1'050'000).released) << "a split repeat pair is no release";
  lease.key(DriveKey::kForward, true, 1'080'000);
  lease.key(DriveKey::kForward, false, 1'100'000);  // let go
  EXPECT_FALSE(lease.request(1'200'000).released);
  EXPECT_TRUE(lease.request(1'260'000).released) << "nothing held for 150 ms";
  // A text field takes the keyboard with Up down: it is blocked until the keyboard shows it up
  lease.key(DriveKey::kForward, true, 2'000'000);
  lease.block_held_keys();
  lease.release_all();
  EXPECT_FALSE(lease.request(2'300'000).released);
  lease.key(DriveKey::kForward, true, 2'400'000);  // its auto-repeat once the field lets the keyboard go
  EXPECT_FALSE(lease.request(2'410'000).active) << "an arrow still down from the text field drove";
  lease.keys_physically_down(up_down, 2'450'000);
  lease.keys_physically_down(none, 2'500'000);
  lease.keys_physically_down(none, 2'700'000);
  EXPECT_TRUE(lease.request(2'900'000).released);
  // The gamepad's dead-man button, whatever release_all (focus, a text field) did with the sample
  GamepadSample pad{true, true, 1.0, 0.0};
  lease.gamepad(pad, 3'000'000);
  lease.release_all();
  EXPECT_FALSE(lease.request(3'010'000).released);
  pad.enable_held = false;
  lease.gamepad(pad, 3'020'000);
  EXPECT_TRUE(lease.request(3'200'000).released);
}

TEST(DriveLease, GamepadDrivesOnlyWithTheDeadManButton) {
  DriveLease lease(0.5, 0.2, 0.5);
  GamepadSample pad{true, false, 1.0, 0.0};
  lease.gamepad(pad, 1000);
  EXPECT_FALSE(lease.request(1000).active);
  pad.enable_held = true;
  pad.forward = 0.5;
  pad.turn = 0.05;  // inside the dead zone
  lease.gamepad(pad, 2000);
  const ManualRequest r = lease.request(2000);
  EXPECT_TRUE(r.active);
  EXPECT_DOUBLE_EQ(r.v_mps, 0.1);
  EXPECT_DOUBLE_EQ(r.omega_radps, 0.0);
  pad.connected = false;  // unplugged mid-drive
  lease.gamepad(pad, 3000);
  EXPECT_FALSE(lease.request(3000).active);
}

// The whole console stack (engine loop, controller, lease) with the simulated robot on the simulated clock:
// the same EngineRunner the console runs, stepped in lockstep with the world, so the test sees events in
// simulated time and no busy machine changes what it sees.
class ConsoleStack : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    robot_ = Robot::create(config_, ClockKind::kSimulated, error);
    ASSERT_TRUE(robot_) << error;
    clock_ =
        std::make_unique<SimulatedClock>(1000, [this](std::uint64_t t) { robot_->lockstep->advance_to(t); });
    engine_ = std::make_unique<Engine>(config_, *robot_->board, *robot_->camera);
    ASSERT_TRUE(engine_->open(clock_->now_us(), error)) << error;
    runner_ = std::make_unique<EngineRunner>(*engine_, *clock_, config_.control.rate_hz);
    controller_ = std::make_unique<ConsoleController>(*runner_, config_.control);
    ASSERT_TRUE(
        wait_for([&](const EngineSnapshot& s) { return s.link == hal::LinkState::kUp && s.pose_known; }, 5s))
        << "the simulated board never answered, or no pose";
  }
  std::uint64_t now() const { return clock_->now_us(); }
  // Runs the engine for `duration` of simulated time with the UI's per-frame update every 33 ms, each
  // renewing the `held` keys (X-style auto-repeat); stops early when `done` holds after a step.
  template <class Predicate>
  bool run(std::chrono::milliseconds duration, std::initializer_list<DriveKey> held, Predicate done,
           bool ui_updates = true) {
    const std::uint64_t end = now() + static_cast<std::uint64_t>(duration.count()) * 1000;
    std::uint64_t next_frame = now();
    bool reached = false;
    runner_->run_until(
        [&](std::uint64_t t) {
          if (done(runner_->snapshot())) {
            reached = true;
            return false;
          }
          if (ui_updates && t >= next_frame) {
            for (DriveKey k : held)
              controller_->key(k, true, t);
            controller_->update(t);
            next_frame = t + 33000;
          }
          return t < end;
        },
        /*keep_going=*/true);
    return reached;
  }
  void frames_for(std::chrono::milliseconds duration, std::initializer_list<DriveKey> held = {}) {
    run(duration, held, [](const EngineSnapshot&) { return false; });
  }
  // UI frames every 33 ms for `duration` of simulated time, each giving the controller `input(t)` (a held
  // gamepad, the pointer drive) before its update.
  template <class Input>
  void frames_with(std::chrono::milliseconds duration, Input input) {
    const std::uint64_t end = now() + static_cast<std::uint64_t>(duration.count()) * 1000;
    std::uint64_t next_frame = now();
    runner_->run_until(
        [&](std::uint64_t t) {
          if (t >= next_frame) {
            input(t);
            controller_->update(t);
            next_frame = t + 33000;
          }
          return t < end;
        },
        /*keep_going=*/true);
  }
  template <class Predicate>
  bool wait_for(Predicate done, std::chrono::milliseconds timeout) {
    return run(timeout, {}, done);
  }
  AumerConfig config_;
  std::unique_ptr<Robot> robot_;
  std::unique_ptr<SimulatedClock> clock_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<EngineRunner> runner_;
  std::unique_ptr<ConsoleController> controller_;
};

TEST_F(ConsoleStack, UpArrowDrivesForwardAndKeyUpStops) {
  controller_->key(DriveKey::kForward, true, now());
  frames_for(1000ms, {DriveKey::kForward});
  EngineSnapshot s = runner_->snapshot();
  EXPECT_NEAR(s.cmd_v_mps, config_.control.manual_speed_mps, 1e-9);
  EXPECT_GT(s.cmd_left_mradps, 2000);  // 0.2 m/s on 88 mm wheels: 2.27 rad/s
  EXPECT_EQ(s.cmd_left_mradps, s.cmd_right_mradps);
  ASSERT_TRUE(s.telemetry);
  EXPECT_GT(s.telemetry->left_speed_mradps, 1500) << "the firmware's PI loop drives the wheels";
  EXPECT_GT(robot_->true_pose()->y_m, 0.05);
  controller_->key(DriveKey::kForward, false, now());
  controller_->update(now());
  EXPECT_TRUE(wait_for(
      [](const EngineSnapshot& x) { return x.cmd_left_mradps == 0 && x.cmd_right_mradps == 0; }, 20ms))
      << "key-up stops within one engine step";
}

// The turn slider's right, through the mouse drive, the controller and the engine to the simulated robot:
// it turns clockwise (its heading, counter-clockwise from Y_w, falls), as the Right arrow does.
TEST_F(ConsoleStack, TheTurnSliderDraggedRightTurnsTheRobotRight) {
  const double heading_before_rad = robot_->true_pose()->heading_rad;
  const std::uint64_t end = now() + 1'000'000;
  std::uint64_t next_frame = now();
  runner_->run_until(
      [&](std::uint64_t t) {
        if (t >= next_frame) {  // the window's frame: HOLD TO DRIVE held, the slider at "right 0.50 rad/s"
          controller_->pointer(true, 0.1, omega_from_turn_right_radps(0.5), t);
          controller_->update(t);
          next_frame = t + 33000;
        }
        return t < end;
      },
      /*keep_going=*/true);
  EXPECT_LT(runner_->snapshot().cmd_omega_radps, -0.1);
  EXPECT_LT(robot_->true_pose()->heading_rad, heading_before_rad - 0.1) << "it turned left";
  controller_->pointer(false, 0.1, 0.0, now());
  controller_->update(now());
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.cmd_omega_radps == 0.0; }, 100ms))
      << "let go: it stops";
}

TEST_F(ConsoleStack, LostKeyUpStopsWhenTheLeaseRunsOut) {
  const std::uint64_t pressed = now();
  controller_->key(DriveKey::kForward, true, now());  // pressed once, then nothing: the key-up was lost
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.cmd_v_mps > 0.1; }, 100ms));
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.cmd_v_mps == 0.0; }, 1000ms));
  const double stopped_after_s = (now() - pressed) * 1e-6;
  EXPECT_GT(stopped_after_s, 0.49) << "the lease holds for its 0.5 s";
  EXPECT_LT(stopped_after_s, 0.56) << "and not longer than one UI frame and one step more";
}

TEST_F(ConsoleStack, FocusLossAndTextFocusStop) {
  frames_for(300ms, {DriveKey::kForward});
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1);
  controller_->focus_lost();
  controller_->update(now());
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.cmd_v_mps == 0.0; }, 20ms));
  frames_for(300ms, {DriveKey::kForward});
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1);
  controller_->text_focus(true);  // the operator clicked into the tension spinner
  frames_for(100ms, {DriveKey::kForward});
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0) << "arrows edit the field, they do not drive";
  std::uint64_t seen = 0;
  bool said_released = false;
  for (const EngineEvent& e : runner_->events_since(seen))
    said_released |=
        e.text.find("a text field took the keyboard: manual driving released") != std::string::npos;
  EXPECT_TRUE(said_released) << "the robot stopped, and nothing said why (operator tryout)";
  // and says so once while a field has the keyboard (the window calls this on an arrow's press)
  const auto typing_notices = [&] {
    int count = 0;
    for (const EngineEvent& e : runner_->events_since(seen))
      count += e.text.find("a text field has the keyboard: the arrows do not drive") != std::string::npos;
    return count;
  };
  controller_->drive_key_while_typing(DriveKey::kLeft);
  controller_->drive_key_while_typing(DriveKey::kRight);
  frames_for(100ms);
  EXPECT_EQ(typing_notices(), 1);
  controller_->text_focus(false);
  controller_->text_focus(true);
  controller_->drive_key_while_typing(DriveKey::kForward);
  frames_for(100ms);
  EXPECT_EQ(typing_notices(), 1) << "said again once the keyboard has been out of the fields";
}

// Operator tryout: Enter in the look-ahead field, then Right held 0.1 s later while the field still had the
// keyboard: "the arrows do not drive", and about a second later (X's auto-repeat, the field gone) the robot
// turned, the notice still on screen. The arrow pressed into the field drives only once let go and pressed
// again.
TEST_F(ConsoleStack, AnArrowPressedWhileTypingDrivesOnlyOncePressedAgain) {
  controller_->text_focus(true);
  controller_->drive_key_while_typing(DriveKey::kRight);  // its press went to the field
  frames_for(100ms);
  controller_->text_focus(false);          // Enter: the arrows are the robot's again
  frames_for(1500ms, {DriveKey::kRight});  // Right still held: X's auto-repeat
  EXPECT_EQ(runner_->snapshot().cmd_omega_radps, 0.0) << "the held arrow drove after the notice said not";
  const bool none_down[4] = {false, false, false, false};
  frames_with(300ms, [&](std::uint64_t t) { controller_->lease().keys_physically_down(none_down, t); });
  frames_for(300ms, {DriveKey::kRight});  // let go, pressed again
  EXPECT_LT(runner_->snapshot().cmd_omega_radps, -0.1) << "pressed again, it turns right";
}

TEST_F(ConsoleStack, EngineStopsWhenTheUiStopsRenewing) {
  const std::uint64_t t = now();
  runner_->post([t](Engine& e) { e.set_manual(0.2, 0.0, t); });
  run(
      200ms, {}, [](const EngineSnapshot&) { return false; }, /*ui_updates=*/false);
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1);
  run(
      400ms, {}, [](const EngineSnapshot&) { return false; }, /*ui_updates=*/false);  // a hung UI thread
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0);
}

TEST_F(ConsoleStack, StartTracksAndStopReturnsToManualStopped) {
  controller_->start();
  EXPECT_TRUE(wait_for([&](const EngineSnapshot& x) { return x.cmd_v_mps > 0.2; }, 500ms));
  EngineSnapshot s = runner_->snapshot();
  EXPECT_EQ(s.mode, control::Mode::kAuto);
  EXPECT_EQ(s.auto_state, control::AutoState::kTracking);
  EXPECT_TRUE(s.spline_valid);
  frames_for(500ms);
  controller_->stop();
  frames_for(10ms);
  s = runner_->snapshot();
  EXPECT_EQ(s.mode, control::Mode::kManual);
  EXPECT_EQ(s.cmd_v_mps, 0.0);
  EXPECT_EQ(s.cmd_left_mradps, 0);
}

// Operator tryout: STOP held down with the mouse (or Esc, or Space), F5 started autonomous driving under it.
// While a Stop input is held Start is refused, saying why; let go, Start starts.
TEST_F(ConsoleStack, StartIsRefusedWhileStopIsHeld) {
  frames_for(1500ms);  // a pose
  controller_->stop_held(true);
  controller_->stop();
  controller_->start();
  frames_for(300ms);
  std::uint64_t seen = 0;
  bool refused = false;
  for (const EngineEvent& e : runner_->events_since(seen))
    refused |= e.text ==
               "autonomous: Start refused: Stop is held (Esc, Space, the STOP button or the gamepad's B): "
               "let go of it first";
  EXPECT_TRUE(refused);
  EXPECT_EQ(runner_->snapshot().mode, control::Mode::kManual);
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0);
  controller_->stop_held(false);
  controller_->start();
  frames_for(300ms);
  EXPECT_EQ(runner_->snapshot().mode, control::Mode::kAuto) << runner_->snapshot().reason;
}

// Review: the gamepad's dead-man held through an Esc held down was told as "pressed under it"; what the Stop
// itself latched is told by the Stop, once.
TEST_F(ConsoleStack, WhatTheStopItselfLatchedIsNotToldAsPressedUnderIt) {
  const GamepadSample pad{true, true, 1.0, 0.0};  // LB held, stick forward
  const auto pad_frames = [&](std::chrono::milliseconds duration) {
    frames_with(duration, [&](std::uint64_t t) { controller_->gamepad(pad, t); });
  };
  pad_frames(500ms);
  ASSERT_GT(runner_->snapshot().cmd_v_mps, 0.05) << "the gamepad drives";
  controller_->stop_held(true);
  controller_->stop();
  pad_frames(500ms);
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0);
  std::uint64_t seen = 0;
  for (const EngineEvent& e : runner_->events_since(seen))
    EXPECT_EQ(e.text.find("pressed under it"), std::string::npos) << e.text;
  controller_->stop_held(false);
}

// Operator tryout: Space (or the STOP button) held down and Up pressed under it, the robot drove; the mouse
// drive too. Stop wins while it is held: nothing drives, a notice says why, and what was pressed under it
// drives only once let go and pressed again after the Stop.
TEST_F(ConsoleStack, NoDriveInputDrivesWhileStopIsHeld) {
  frames_for(500ms);
  controller_->stop_held(true);
  controller_->stop();
  const double y_before_m = robot_->true_pose()->y_m;
  controller_->key(DriveKey::kForward, true, now());
  frames_for(1000ms, {DriveKey::kForward});
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0) << "Up pressed under a held Stop drove";
  controller_->key(DriveKey::kForward, false, now());
  const auto hold_pointer = [&](std::chrono::milliseconds duration) {
    double most_mps = 0.0;                        // the command stands between frames: sampled at each
    frames_with(duration, [&](std::uint64_t t) {  // the window's frame: HOLD TO DRIVE held
      most_mps = std::max(most_mps, runner_->snapshot().cmd_v_mps);
      controller_->pointer(true, 0.2, 0.0, t);
    });
    return std::max(most_mps, runner_->snapshot().cmd_v_mps);
  };
  EXPECT_EQ(hold_pointer(500ms), 0.0) << "the mouse drive under a held Stop drove";
  EXPECT_LT(std::abs(robot_->true_pose()->y_m - y_before_m), 0.002);
  std::uint64_t seen = 0;
  int told = 0;
  for (const EngineEvent& e : runner_->events_since(seen))
    told += e.text.find("Stop is held (Esc, Space, the STOP button or the gamepad's B): nothing drives") !=
            std::string::npos;
  EXPECT_EQ(told, 1) << "said why, once a hold";
  controller_->stop_held(false);
  EXPECT_EQ(hold_pointer(300ms), 0.0) << "held from under the Stop: let go and pressed again first";
  controller_->pointer(false, 0.2, 0.0, now());
  controller_->update(now());
  frames_for(200ms);
  EXPECT_GT(hold_pointer(500ms), 0.1) << "pressed again after the Stop: it drives";
  controller_->pointer(false, 0.2, 0.0, now());
  controller_->update(now());
  const bool none_down[4] = {false, false, false, false};  // the keyboard's own state: Up is up
  controller_->lease().keys_physically_down(none_down, now());
  frames_for(200ms);
  controller_->lease().keys_physically_down(none_down, now());
  controller_->key(DriveKey::kForward, true, now());
  frames_for(300ms, {DriveKey::kForward});
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1) << "Up pressed after the Stop drives";
}

TEST_F(ConsoleStack, StartWithTheMotorsOffIsRefusedAndEnablingThemNeverDrives) {
  controller_->set_motors_enabled(false);
  frames_for(100ms);
  controller_->start();
  frames_for(100ms);
  std::uint64_t seen = 0;
  bool refused = false;
  for (const EngineEvent& e : runner_->events_since(seen))
    refused |= e.text.find("Start refused: the motors are disabled") != std::string::npos;
  EXPECT_TRUE(refused);
  EXPECT_EQ(runner_->snapshot().mode, control::Mode::kManual);
  controller_->set_motors_enabled(true);
  frames_for(1000ms);
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0) << "enabling the motors starts nothing by itself";
  EXPECT_LT(std::abs(robot_->true_pose()->y_m), 0.002);
}

// The spinners' values (tryout: Kc 1000000 went to the board as 255, tension 0 as 0.1, without a word): out
// of range is refused with a notice naming the range, and the engine keeps what it had.
// Operator tryout: a config's lateral target of 0.9 m (its schema allowed ±5 then; now the wheels must clear
// the 2 m corridor's walls, ±0.794 m) could not be stepped back: the "−" from it, 0.89 m, is outside the live
// ±0.5 m and was refused. A step towards the range is taken; one away from it, or past the range's other
// side, is not.
TEST_F(ConsoleStack, AConfigValueOutsideTheLiveRangeCanBeSteppedBackIntoIt) {
  ControlConfig control = config_.control;
  control.lateral_target_m = 0.75;
  ConsoleController from_config(*runner_, control);
  TrackerTuning tuning{0.75, control.lookahead_m, control.tension_m};
  auto lateral = [&](double m) {
    tuning.lateral_target_m = m;
    return from_config.set_tuning(tuning);
  };
  EXPECT_TRUE(lateral(0.74)) << "a step back";
  EXPECT_FALSE(lateral(-0.7)) << "less far out, but on the other side: a 1.44 m step";
  EXPECT_FALSE(lateral(0.76)) << "further out than the value in force";
  EXPECT_TRUE(lateral(0.6));
  EXPECT_FALSE(lateral(0.65)) << "out again";
  EXPECT_FALSE(lateral(-0.6)) << "as far out on the other side";
  EXPECT_TRUE(lateral(0.5));
  EXPECT_FALSE(lateral(0.55)) << "once inside, the live range holds";
}

TEST_F(ConsoleStack, OutOfRangeTuningAndGainsAreRefusedAndChangeNothing) {
  const EngineSnapshot before = runner_->snapshot();
  TrackerTuning tuning = before.tuning;
  tuning.tension_m = 0.1;
  EXPECT_FALSE(controller_->set_tuning(tuning));
  tuning = before.tuning;
  tuning.lateral_target_m = std::nan("");
  EXPECT_FALSE(controller_->set_tuning(tuning));
  EXPECT_FALSE(controller_->set_gains(1000000, 5));
  EXPECT_FALSE(controller_->set_gains(8, -5));
  EXPECT_FALSE(controller_->set_gains(0, 0));  // nothing would ever drive (operator tryout)
  frames_for(100ms);
  std::vector<std::string> refusals;
  std::uint64_t seen = 0;
  for (const EngineEvent& e : runner_->events_since(seen))
    if (e.text.find("refused") != std::string::npos) refusals.push_back(e.text);
  ASSERT_EQ(refusals.size(), 5u);
  EXPECT_NE(refusals[4].find("gains Kc 0, Ki 0 refused: the speed loop's output would always be zero"),
            std::string::npos)
      << refusals[4];
  EXPECT_NE(refusals[0].find("tension 0.1 m refused: it must be from 1.0 to 5.0 m"), std::string::npos)
      << refusals[0];
  EXPECT_NE(refusals[1].find("lateral target nan m refused: it must be from -0.5 to 0.5 m"),
            std::string::npos)
      << refusals[1];
  EXPECT_NE(refusals[2].find("gains Kc 1000000, Ki 5 refused"), std::string::npos) << refusals[2];
  EXPECT_NE(refusals[3].find("0 to 255"), std::string::npos) << refusals[3];
  const EngineSnapshot after = runner_->snapshot();
  EXPECT_EQ(after.tuning.tension_m, before.tuning.tension_m);
  EXPECT_EQ(after.tuning.lateral_target_m, before.tuning.lateral_target_m);
  EXPECT_EQ(after.kc, before.kc);
  EXPECT_EQ(after.ki, before.ki);
  // In range, both are applied.
  tuning = before.tuning;
  tuning.lateral_target_m = 0.25;
  EXPECT_TRUE(controller_->set_tuning(tuning));
  EXPECT_TRUE(controller_->set_gains(12, 6));
  frames_for(100ms);
  EXPECT_EQ(runner_->snapshot().tuning.lateral_target_m, 0.25);
  EXPECT_EQ(runner_->snapshot().kc, 12);
  EXPECT_EQ(runner_->snapshot().ki, 6);
}

TEST_F(ConsoleStack, LinkLostIsShownAndNothingIsCommanded) {
  controller_->start();
  frames_for(300ms);
  robot_->set_line_cut(true);
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.link == hal::LinkState::kSilent; }, 1500ms));
  frames_for(200ms);
  const EngineSnapshot s = runner_->snapshot();
  EXPECT_EQ(s.cmd_v_mps, 0.0);
  EXPECT_NE(s.reason.find("link"), std::string::npos) << s.reason;
  // The board's own watchdog stopped the wheels (no command reached it for longer than its watchdog).
  frames_for(600ms);
  const double y0 = robot_->true_pose()->y_m;
  frames_for(300ms);
  EXPECT_NEAR(robot_->true_pose()->y_m, y0, 0.005);
  robot_->set_line_cut(false);
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.link == hal::LinkState::kUp; }, 1500ms))
      << "recovers without a restart";
}

// Review: an input held through a cut link is latched by the engine until it is let go; a zero the console
// sends while it is still held (its lease lapsing when the repeats pause, a text field taking the keyboard
// while the gamepad's dead-man button is held) is no release.
TEST_F(ConsoleStack, AnInputHeldThroughACutLinkDrivesOnlyOnceLetGo) {
  auto cut_and_restore = [&](const std::function<void(std::chrono::milliseconds)>& hold) {
    robot_->set_line_cut(true);
    ASSERT_TRUE(wait_for([](const EngineSnapshot& x) { return x.link == hal::LinkState::kSilent; }, 1500ms));
    hold(500ms);
    robot_->set_line_cut(false);
    hold(1500ms);  // the link back, the input still held
  };
  // An arrow, its repeats pausing for 1.6 s while it stays down (a remote desktop's stall): the lease lapses
  controller_->key(DriveKey::kForward, true, now());
  cut_and_restore([&](std::chrono::milliseconds d) { frames_for(d, {DriveKey::kForward}); });
  frames_for(1600ms);  // no repeats, the key still down: the console's request lapses to zero
  ASSERT_EQ(runner_->snapshot().link, hal::LinkState::kUp);
  const double y0 = robot_->true_pose()->y_m;
  frames_for(1000ms, {DriveKey::kForward});  // the repeats resume
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0) << "a lapsed lease freed the latch";
  EXPECT_NEAR(robot_->true_pose()->y_m, y0, 0.005);
  controller_->key(DriveKey::kForward, false, now());  // let go (for longer than a repeat's gap)
  frames_for(200ms);
  controller_->key(DriveKey::kForward, true, now());  // and pressed again
  frames_for(500ms, {DriveKey::kForward});
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1) << "a fresh press drives";
  controller_->key(DriveKey::kForward, false, now());
  frames_for(200ms);
  // The gamepad's dead-man button held with the stick forward; a text field takes the keyboard and gives it
  // back, the button held all along
  GamepadSample pad;
  pad.connected = pad.enable_held = true;
  pad.forward = 1.0;
  auto hold_pad = [&](std::chrono::milliseconds d, bool typing) {
    const std::uint64_t end = now() + std::uint64_t(d.count()) * 1000;
    std::uint64_t next_frame = now();
    runner_->run_until(
        [&](std::uint64_t t) {
          if (t >= next_frame) {
            controller_->gamepad(pad, t);
            controller_->text_focus(typing);
            controller_->update(t);
            next_frame = t + 33000;
          }
          return t < end;
        },
        /*keep_going=*/true);
  };
  cut_and_restore([&](std::chrono::milliseconds d) { hold_pad(d, false); });
  hold_pad(300ms, true);
  const double y1 = robot_->true_pose()->y_m;
  hold_pad(1000ms, false);
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0) << "the text field's zero freed the latch";
  EXPECT_NEAR(robot_->true_pose()->y_m, y1, 0.005);
  pad.enable_held = false;  // let go
  hold_pad(200ms, false);
  pad.enable_held = true;
  hold_pad(500ms, false);
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1) << "pressed again, the gamepad drives";
}

// The real-time stack as the console runs it (the firmware on a pseudo-terminal, the serial backend, the
// engine thread on the monotonic clock). Events, not timings: each wait is a generous bound on a condition.
TEST(ConsoleStackRealTime, ThePtyRobotDrivesOnAHeldKeyAndStops) {
  AumerConfig config;
  std::string error;
  auto robot = Robot::create(config, ClockKind::kMonotonic, error);
  ASSERT_TRUE(robot) << error;
  MonotonicClock clock;
  Engine engine(config, *robot->board, *robot->camera);
  ASSERT_TRUE(engine.open(clock.now_us(), error)) << error;
  EngineRunner runner(engine, clock, config.control.rate_hz);
  runner.start();
  ConsoleController controller(runner, config.control);
  const auto wait_for = [&](auto done, bool hold) {
    for (int i = 0; i < 500; ++i) {  // at most 10 s
      if (hold) controller.key(DriveKey::kForward, true, clock.now_us());
      controller.update(clock.now_us());
      if (done(runner.snapshot())) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  };
  EXPECT_TRUE(
      wait_for([](const EngineSnapshot& s) { return s.link == hal::LinkState::kUp && s.pose_known; }, false));
  EXPECT_TRUE(wait_for(
      [](const EngineSnapshot& s) { return s.telemetry && s.telemetry->left_speed_mradps > 1500; }, true))
      << "the firmware on the pty drives the wheels";
  controller.key(DriveKey::kForward, false, clock.now_us());
  EXPECT_TRUE(wait_for([](const EngineSnapshot& s) { return s.cmd_v_mps == 0.0; }, false));
  EXPECT_TRUE(wait_for(
      [](const EngineSnapshot& s) { return s.telemetry && std::abs(s.telemetry->left_speed_mradps) < 50; },
      false));
  EXPECT_GT(robot->true_pose()->y_m, 0.02);
  runner.stop();
}

TEST(ConsoleScript, BadLinesAreNamed) {
  const std::string path = testing::TempDir() + "/bad_script.txt";
  std::ofstream(path) << "0.5 key-down up\n1.0 jump\n";
  std::vector<ScriptStep> steps;
  std::string error;
  EXPECT_FALSE(parse_console_script(path, steps, error));
  EXPECT_NE(error.find("bad_script.txt:2: unknown action 'jump'"), std::string::npos) << error;
  std::ofstream(path) << "0.5 key-hold up 0.1\n";
  steps.clear();
  ASSERT_TRUE(parse_console_script(path, steps, error)) << error;
  EXPECT_EQ(steps.front().action, "key-down");
  EXPECT_EQ(steps.back().action, "key-up");
  EXPECT_NEAR(steps.back().at_s, 0.6, 1e-9);
  // Bounded: a 1 kB script of hour-long holds expanded to 837 MB; a time of 1e12 s never came.
  {
    std::ofstream big(path);
    for (int i = 0; i < 50; ++i)
      big << "0 key-hold up 3600\n";
  }
  steps.clear();
  EXPECT_FALSE(parse_console_script(path, steps, error));
  EXPECT_NE(error.find("bad_script.txt:5: the script's held keys add up to more than 500000"),
            std::string::npos)
      << error;
  std::ofstream(path) << "1e12 quit\n";
  steps.clear();
  EXPECT_FALSE(parse_console_script(path, steps, error));
  EXPECT_NE(error.find("bad_script.txt:1: '1e12' is later than a day"), std::string::npos) << error;
  // A binary file's bytes are quoted as '?', none past ASCII (0x9B is CSI to an 8-bit terminal), and cut
  // (integrator tryout: the bytes of an executable given as the script reached the terminal)
  std::ofstream(path, std::ios::binary) << std::string(
                                               "\x7f"
                                               "ELF\x9b\x1b[2J\xc3\xa9") +
                                               std::string(400, 'x') + " quit\n";
  steps.clear();
  EXPECT_FALSE(parse_console_script(path, steps, error));
  EXPECT_NE(error.find("bad_script.txt:1: '?ELF??[2J??xxx"), std::string::npos) << error;
  EXPECT_LT(error.size(), path.size() + 180) << error;
  for (const char c : error)
    EXPECT_TRUE(c >= 0x20 && c < 0x7F) << int(static_cast<unsigned char>(c));
  // AND the parser's own words stay whole (review: its "±" became "??")
  std::ofstream(path) << "1 pointer-hold 5 0 1\n2 quit\n";
  steps.clear();
  EXPECT_FALSE(parse_console_script(path, steps, error));
  EXPECT_NE(error.find("speed within ±1 m/s"), std::string::npos) << error;
}

}  // namespace
}  // namespace aumer::app

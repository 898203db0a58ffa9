// Pose tracking (§6.6), the navigator (§6.2.3), odometry (§4.5.2) and the team's filter: hand-checked values,
// the spline's endpoint conditions, the curvature sign, the loop guard, and the stable (tension, look-ahead)
// region on the linearised loop.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/control/drive_command.h"
#include "core/control/navigator.h"
#include "core/control/pose_tracker.h"
#include "core/control/wheel_monitor.h"
#include "core/fusion/pose_filter.h"
#include "core/odometry/odometry.h"

namespace aumer {
namespace {

constexpr double kDeg = M_PI / 180.0;

TEST(CardinalSpline, MeetsItsEndpointPositionsAndTangents) {
  const control::TrackerPose pose{0.2, 3.0, 10 * kDeg};
  const control::CardinalSpline s = control::make_tracking_spline(pose, 0.0, 1.2, 1.524);
  EXPECT_TRUE(s.position(0).isApprox(Eigen::Vector2d(0.2, 3.0)));
  EXPECT_TRUE(
      s.position(1).isApprox(Eigen::Vector2d(0.0, 4.2)));  // eq. 6.76: the target on the line, 1.2 m on
  // eqs. 6.77–6.78: tangents of length s along the current and desired headings.
  EXPECT_TRUE(
      s.first_derivative(0).isApprox(1.524 * Eigen::Vector2d(-std::sin(10 * kDeg), std::cos(10 * kDeg))));
  EXPECT_TRUE(s.first_derivative(1).isApprox(Eigen::Vector2d(0.0, 1.524)));
}

TEST(CardinalSpline, CurvatureAtTheOriginByHand) {
  // On the line, heading 0, offset e: S'(0) = (0, s), S''(0) = 6(p1 − p0) − 4T0 − 2T1 = (6e, 6L − 6s), so
  // κ(0) = (S'_x S''_y − S'_y S''_x)/|S'|³ = −6e/s².
  const double s = 1.524, L = 1.2, e = -0.1;  // the target 0.1 m to the left
  const control::CardinalSpline spline = control::make_tracking_spline({0.1, 0.0, 0.0}, 0.0, L, s);
  EXPECT_NEAR(spline.curvature(0), -6 * e / (s * s), 1e-12);
  // Positive curvature turns left: a target to the left gives κ > 0, to the right κ < 0.
  EXPECT_GT(control::cardinal_spline_steering({0.1, 0.0, 0.0}, 0.0, L, s).curvature_per_m, 0.0);
  EXPECT_LT(control::cardinal_spline_steering({-0.1, 0.0, 0.0}, 0.0, L, s).curvature_per_m, 0.0);
  // Nose left of the line direction (θ > 0) steers right.
  EXPECT_LT(control::cardinal_spline_steering({0.0, 0.0, 5 * kDeg}, 0.0, L, s).curvature_per_m, 0.0);
}

TEST(PurePursuit, ArcThroughTheGoal) {
  // Goal 0.2 m left and 1.2 m ahead: κ = 2·0.2/(0.2² + 1.2²).
  const auto c = control::pure_pursuit_steering({0.2, 0.0, 0.0}, 0.0, 1.2);
  EXPECT_NEAR(c.curvature_per_m, 2 * 0.2 / (0.04 + 1.44), 1e-12);
  EXPECT_NEAR(control::pure_pursuit_steering({0.0, 0.0, 0.0}, 0.0, 1.2).curvature_per_m, 0.0, 1e-12);
}

TEST(CardinalSpline, LoopingSplineFallsBackToPurePursuit) {
  // Fig. 7.9's case: a long tension against a short look-ahead with the vehicle turned away makes the spline
  // run backwards; the command must still turn towards the line.
  const control::TrackerPose turned_away{0.0, 0.0, 60 * kDeg};  // nose far to the left
  const auto c = control::cardinal_spline_steering(turned_away, 0.0, 0.4, 3.0);
  EXPECT_TRUE(c.spline_degenerate);
  EXPECT_LT(c.curvature_per_m, 0.0);  // turn right, back to the line
  EXPECT_FALSE(control::cardinal_spline_steering({0.05, 0.0, 2 * kDeg}, 0.0, 1.2, 1.524).spline_degenerate);
}

// Closed loop of the kinematic vehicle at 0.23 m/s with the controller every 66 ms: converges from 0.3 m?
struct LoopResult {
  bool converged;
  bool looped;
  double overshoot_m;
};
LoopResult run_loop(double tension, double lookahead) {
  control::TrackerPose pose{0.3, 0.0, 0.0};
  const double v = 0.23, dt = 0.066;
  bool looped = false, crossed = false;
  double overshoot = 0;
  for (int k = 0; k < 1300; ++k) {  // 86 s, 20 m
    const auto c = control::cardinal_spline_steering(pose, 0.0, lookahead, tension);
    looped |= c.spline_degenerate;
    const double omega = c.curvature_per_m * v;
    pose.heading_rad += omega * dt;
    pose.x_m += -v * std::sin(pose.heading_rad) * dt;
    pose.y_m += v * std::cos(pose.heading_rad) * dt;
    if (pose.x_m < 0) crossed = true;
    if (crossed) overshoot = std::max(overshoot, -pose.x_m);
    if (std::abs(pose.heading_rad) > 40 * kDeg) return {false, looped, overshoot};
  }
  return {std::abs(pose.x_m) < 0.02 && std::abs(pose.heading_rad) < 1 * kDeg, looped, overshoot};
}

TEST(CardinalSpline, StableRegionOfTensionAndLookahead) {
  // The map of §7.4's open question, printed for the record; the thesis settings lie inside it.
  std::string map = "tension\\lookahead";
  const double lookaheads[] = {0.4, 0.8, 1.2, 1.6, 2.0, 2.4};
  for (double L : lookaheads)
    map += "  " + std::to_string(L).substr(0, 3);
  map += "\n";
  int stable = 0;
  for (double s : {0.5, 1.0, 1.524, 1.905, 2.286, 3.0, 4.0, 5.0}) {
    char label[16];
    std::snprintf(label, sizeof label, "%5.3f         ", s);
    map += label;
    for (double L : lookaheads) {
      const LoopResult r = run_loop(s, L);
      map += r.converged ? (r.looped ? "   p " : r.overshoot_m > 0.03 ? "   ~ " : "   + ") : "   x ";
      stable += r.converged;
    }
    map += "\n";
  }
  std::printf(
      "From 0.3 m off the line at 0.23 m/s, 66 ms steps, 20 m: + converges (overshoot < 3 cm), ~ converges "
      "with\n"
      "more overshoot, p converges only through the pure-pursuit fallback (the spline looped), x does "
      "not:\n%s",
      map.c_str());
  RecordProperty("stable_cells", stable);
  for (double s : {1.524, 1.905, 2.286})
    EXPECT_TRUE(run_loop(s, 1.2).converged) << s;
  // Tension well beyond 3× the look-ahead flips the heading term of κ(0) = ((2s − 6L)θ − 6e)/s²: the spline
  // loops, and only the guard keeps the robot on course.
  EXPECT_TRUE(run_loop(5.0, 0.8).looped);
  EXPECT_FALSE(run_loop(1.524, 1.2).looped);
}

// The damping of the linearised spline loop, ζ = (3L − s)/(√6·s), against the closed loop simulated on the
// kinematic unicycle (x' = −v·sin θ, θ' = v·κ) with the product's steering law: the first overshoot of a
// small offset gives ζ = −ln M/√(π² + ln² M).
double simulated_damping(double lookahead_m, double tension_m, bool damped_law) {
  control::TrackerPose pose{0.02, 0.0, 0.0};
  const double v = 0.23, dt = 0.005;
  double extreme = 0.0;
  bool crossed = false;
  for (int i = 0; i < 200000; ++i) {
    const control::SteeringCommand c =
        damped_law ? control::steer(control::Controller::kSpline, pose, 0.0, lookahead_m, tension_m)
                   : control::cardinal_spline_steering(pose, 0.0, lookahead_m, tension_m);
    pose.heading_rad += v * c.curvature_per_m * dt;
    pose.x_m += -v * std::sin(pose.heading_rad) * dt;
    pose.y_m += v * std::cos(pose.heading_rad) * dt;
    if (pose.x_m < 0) crossed = true;
    if (crossed) {
      if (pose.x_m < extreme) extreme = pose.x_m;
      if (pose.x_m > 0.5 * extreme && extreme < 0 && pose.x_m > extreme * 0.2) break;  // past the extreme
    }
  }
  const double overshoot = std::max(-extreme / 0.02, 1e-9);
  const double l = std::log(overshoot);
  return -l / std::sqrt(M_PI * M_PI + l * l);
}

TEST(TrackingLaw, LinearisedDampingMatchesTheClosedLoop) {
  for (const double s : {1.524, 1.905, 2.286}) {
    const double predicted = control::linearised_damping(1.2, s);
    EXPECT_NEAR(simulated_damping(1.2, s, false), predicted, 0.05) << "the thesis law at s = " << s;
  }
}

TEST(TrackingLaw, AumersLawIsWellDampedAtEveryTensionAndLookahead) {
  for (const double s : {0.5, 1.0, 1.524, 1.905, 2.286, 3.0, 5.0})
    for (const double lookahead : {0.4, 1.2, 2.4}) {
      const double used = control::steering_lookahead_m(control::Controller::kSpline, lookahead, s);
      EXPECT_GE(control::linearised_damping(used, s), control::kMinDamping - 1e-9);
      const double zeta = simulated_damping(lookahead, s, true);
      EXPECT_GE(zeta, 0.7) << "s = " << s << " m, L = " << lookahead << " m (steering with L = " << used
                           << ")";
      EXPECT_FALSE(
          control::steer(control::Controller::kSpline, {0.3, 0.0, 0.1}, 0.0, lookahead, s).spline_degenerate)
          << "it never loops";
    }
}

TEST(TrackingLaw, SpeedIsRegulatedNearHighCurvature) {
  EXPECT_DOUBLE_EQ(control::regulated_speed_mps(0.23, 0.5), 0.23);           // 2 m radius: full speed
  EXPECT_DOUBLE_EQ(control::regulated_speed_mps(0.23, 2.0), 0.23 * 0.5);     // 0.5 m: half
  EXPECT_DOUBLE_EQ(control::regulated_speed_mps(0.23, 100.0), 0.23 * 0.35);  // never below the floor
}

TEST(Navigator, SlowsThenStopsWhenFeaturesAreLostAndResumes) {
  control::Navigator nav;
  control::NavigatorInputs in;
  in.now_us = 1'000'000;
  std::string reason;
  in.pose_valid = true;
  in.last_vision_us = in.now_us;
  ASSERT_TRUE(nav.start(in, reason));
  EXPECT_TRUE(nav.step(in).drive);
  EXPECT_EQ(nav.state(), control::AutoState::kTracking);
  in.now_us += 1'000'000;  // 1 s without a frame
  auto out = nav.step(in);
  EXPECT_EQ(nav.state(), control::AutoState::kSlowing);
  EXPECT_LT(out.speed_mps, 0.23);
  EXPECT_FALSE(out.reason.empty());
  in.now_us += 2'000'000;
  out = nav.step(in);
  EXPECT_FALSE(out.drive);
  EXPECT_EQ(nav.state(), control::AutoState::kStopped);
  EXPECT_NE(out.reason.find("lost"), std::string::npos);
  EXPECT_TRUE(out.resumed.empty());
  in.last_vision_us = in.now_us;  // features return
  out = nav.step(in);
  EXPECT_TRUE(out.drive);
  EXPECT_EQ(out.resumed, "ceiling features back: tracking") << "the return is named once";
  EXPECT_TRUE(nav.step(in).resumed.empty());
  // Beyond ±20° the runners leave the view: stop and say so, in the same words whatever the heading (the
  // engine logs each new reason; a heading in the text logged a line per degree while the robot coasted).
  in.heading_rad = 25 * kDeg;
  out = nav.step(in);
  EXPECT_FALSE(out.drive);
  EXPECT_EQ(out.reason, "heading beyond ±20°: the runners are out of view; stopped");
  in.heading_rad = 31 * kDeg;
  EXPECT_EQ(nav.step(in).reason, out.reason);
  // A lost link is named as such when it returns, not as features (a review saw "ceiling features back"
  // after a link cut with the runners in view throughout).
  in.heading_rad = 0;
  EXPECT_EQ(nav.step(in).resumed, "heading back inside ±20°: tracking");
  in.link_up = false;
  EXPECT_FALSE(nav.step(in).drive);
  in.link_up = true;
  EXPECT_EQ(nav.step(in).resumed, "motor board link back: tracking");
}

// A fresh pose at t = 1 s, the link up: what a Start needs.
control::NavigatorInputs fresh_pose_at_one_second() {
  control::NavigatorInputs in;
  in.now_us = 1'000'000;
  in.pose_valid = true;
  in.last_vision_us = in.now_us;
  return in;
}

// Operator tryout: after 34 s stopped for a lost link, the robot drove off by itself when the link came
// back. A stop of 5 s ends autonomous driving (a new Start is the operator's); a shorter one resumes.
TEST(Navigator, AStopOfFiveSecondsEndsAutonomousDriving) {
  control::Navigator nav;
  control::NavigatorInputs in = fresh_pose_at_one_second();
  std::string reason;
  ASSERT_TRUE(nav.start(in, reason));
  in.link_up = false;
  for (int i = 0; i < 49; ++i, in.now_us += 100'000, in.last_vision_us = in.now_us)
    EXPECT_FALSE(nav.step(in).drive);
  EXPECT_EQ(nav.mode(), control::Mode::kAuto) << "4.9 s stopped: still waiting";
  in.link_up = true;
  EXPECT_EQ(nav.step(in).resumed, "motor board link back: tracking");
  in.link_up = false;
  control::NavigatorOutput out;
  for (int i = 0; i <= 50; ++i, in.now_us += 100'000, in.last_vision_us = in.now_us)
    out = nav.step(in);
  EXPECT_EQ(nav.mode(), control::Mode::kManual);
  EXPECT_EQ(out.reason, "motor board link down; stopped 5 s: autonomous driving ended, Start again");
  in.link_up = true;
  EXPECT_FALSE(nav.step(in).drive) << "the link back does not restart it";
  EXPECT_EQ(nav.mode(), control::Mode::kManual);
  // Features lost as well: stopped 2 s after the last frame (features_stop_s), ended 5 s later
  ASSERT_TRUE(nav.start(in, reason));
  const std::uint64_t last_frame_us = in.now_us;
  while (nav.mode() == control::Mode::kAuto && in.now_us < last_frame_us + 20'000'000) {
    in.now_us += 10'000;
    nav.step(in);
  }
  EXPECT_NEAR((in.now_us - last_frame_us) * 1e-6, 2.0 + 5.0, 0.02);
}

// Start only what can run, and say why not (issue: a Start that shows AUTO while nothing can move).
// Tryout: a recording that ended mid-drive read "ceiling features lost". With the camera reporting a fault,
// the slowing, the stop and the return are named as the camera's.
TEST(Navigator, ALossWhileTheCameraIsDownIsNamedAsTheCamera) {
  control::Navigator nav;
  control::NavigatorInputs in = fresh_pose_at_one_second();
  std::string reason;
  ASSERT_TRUE(nav.start(in, reason));
  in.camera_down = true;
  in.now_us += 1'000'000;
  EXPECT_EQ(nav.step(in).reason, "camera down: slowing");
  in.now_us += 2'000'000;
  EXPECT_EQ(nav.step(in).reason, "camera down: stopped until its frames return (5 s at most)");
  EXPECT_EQ(nav.state(), control::AutoState::kStopped);
  in.camera_down = false;  // plugged back: no frame from it yet, still the camera's loss
  in.now_us += 100'000;
  EXPECT_EQ(nav.step(in).reason, "camera down: stopped until its frames return (5 s at most)");
  in.last_vision_us = in.last_frame_us = in.now_us;  // its first frame gives a pose
  EXPECT_EQ(nav.step(in).resumed, "camera back: tracking");
  // Down again; back with frames that give no pose (the runners out of view): the features are lost, not
  // the camera (review: "camera down" beside the engine's "camera back").
  in.camera_down = true;
  in.now_us += 3'000'000;
  EXPECT_EQ(nav.step(in).reason, "camera down: stopped until its frames return (5 s at most)");
  in.camera_down = false;
  in.now_us += 100'000;
  in.last_frame_us = in.now_us;
  EXPECT_EQ(nav.step(in).reason, "ceiling features lost: stopped until they return (5 s at most)");
  in.last_vision_us = in.now_us;
  EXPECT_EQ(nav.step(in).resumed, "ceiling features back: tracking");
  // Down again; back with frames held until the engine has judged its roll: still the camera's wait, and
  // its return.
  in.camera_down = true;
  in.now_us += 3'000'000;
  nav.step(in);
  in.camera_down = false;
  in.camera_checking = true;
  in.now_us += 100'000;
  in.last_frame_us = in.now_us;
  EXPECT_EQ(nav.step(in).reason, "camera back, checking its roll: stopped (5 s at most)");
  EXPECT_EQ(nav.state(), control::AutoState::kStopped);
  in.camera_checking = false;
  in.now_us += 100'000;
  in.last_vision_us = in.last_frame_us = in.now_us;
  EXPECT_EQ(nav.step(in).resumed, "camera back: tracking");
  // Held within the grace after a short fault: slowing, named as the camera's.
  in.camera_down = true;
  in.now_us += 700'000;
  EXPECT_EQ(nav.step(in).reason, "camera down: slowing");
  in.camera_down = false;
  in.camera_checking = true;
  in.now_us += 100'000;
  in.last_frame_us = in.now_us;
  EXPECT_EQ(nav.step(in).reason, "camera back, checking its roll: slowing");
}

TEST(Navigator, StartIsRefusedWithoutAFreshPoseInView) {
  control::Navigator nav;
  control::NavigatorInputs in;
  in.now_us = 5'000'000;
  std::string reason;
  EXPECT_FALSE(nav.start(in, reason));
  EXPECT_NE(reason.find("no pose"), std::string::npos) << reason;
  in.pose_valid = true;
  in.last_vision_us = in.now_us - 2'000'000;
  EXPECT_FALSE(nav.start(in, reason));
  EXPECT_NE(reason.find("fresh"), std::string::npos) << reason;
  // Turned past the limit, the pose goes stale because the runners left the view: the refusal says to turn
  // back, with the heading the odometry carries (named as such: it may have drifted) and the last frame's
  // reason, not only that the pose is old.
  in.heading_rad = 43 * kDeg;
  in.last_frame_error = "no runner pair: …";
  EXPECT_FALSE(nav.start(in, reason));
  EXPECT_EQ(reason,
            "no fresh pose, heading by odometry +43.0°, beyond ±20°: the runners are out of view; turn back "
            "towards the line first (last frame: no runner pair: …)");
  in.last_frame_error.clear();
  in.last_vision_us = in.now_us;
  in.heading_rad = -21 * kDeg;
  EXPECT_FALSE(nav.start(in, reason));
  EXPECT_EQ(reason,
            "heading -21.0°, beyond ±20°: the runners are out of view; turn back towards the line first");
  EXPECT_EQ(nav.mode(), control::Mode::kManual);
  in.heading_rad = -12 * kDeg;
  EXPECT_TRUE(nav.start(in, reason)) << reason;
}

// A frame the filter gates refuses Start (it may be an outlier: the next frame clears it), and two that agree
// with each other slow autonomous driving at once, named as a dispute; taken again, it tracks, naming that.
TEST(Navigator, FramesTheFilterGatesRefuseStartAndTwoThatAgreeSlowIt) {
  control::Navigator nav;
  control::NavigatorInputs in;
  in.now_us = 5'000'000;
  in.pose_valid = true;
  in.last_vision_us = in.now_us;
  in.disputing_frames = 1;
  std::string reason;
  EXPECT_FALSE(nav.start(in, reason));
  EXPECT_EQ(reason.rfind("no fresh pose: the filter gates the camera's last frames", 0), 0u) << reason;
  in.disputing_frames = 0;
  ASSERT_TRUE(nav.start(in, reason)) << reason;
  in.disputing_frames = 1;
  EXPECT_TRUE(nav.step(in).reason.empty()) << "one gated frame: driving on";
  EXPECT_EQ(nav.state(), control::AutoState::kTracking);
  in.disputing_frames = 2;
  in.now_us += 33'000;
  const control::NavigatorOutput slowed = nav.step(in);
  EXPECT_EQ(nav.state(), control::AutoState::kSlowing);
  EXPECT_EQ(slowed.reason, "the camera's frames disagree with the odometry: slowing");
  in.disputing_frames = 0;
  in.now_us += 33'000;
  in.last_vision_us = in.now_us;
  EXPECT_EQ(nav.step(in).resumed, "camera and odometry agree again: tracking");
}

// The wheel monitor, by hand: telemetry at the control period (65.6 ms), a command of 2.6 rad/s (0.23 m/s).
// Returns the time of the first report (NaN when none) for a measured speed given as a function of time.
template <typename Measured>
double first_report_s(Measured measured, double command_radps = 2.6, double duration_s = 20.0) {
  control::WheelFollowMonitor monitor;
  const double dt = 0.0656;
  for (double t = dt; t < duration_s; t += dt)
    if (!monitor.update(dt, command_radps, command_radps, measured(t), measured(t)).empty()) return t;
  return NAN;
}

TEST(WheelFollowMonitor, WheelsThatFollowAfterTheirLagAreNeverReported) {
  // A first-order lag of 0.2 s (the speed loop's τ_s is 54 ms; its PI adds to it): 86 % after 0.4 s.
  EXPECT_TRUE(std::isnan(first_report_s([](double t) { return 2.6 * (1 - std::exp(-t / 0.2)); })));
  // Half the command (a weak battery, a slope): still following.
  EXPECT_TRUE(std::isnan(first_report_s([](double) { return 1.3; })));
  // A command under the threshold is not judged, even with the wheel stopped.
  EXPECT_TRUE(std::isnan(first_report_s([](double) { return 0.0; }, 0.4)));
}

TEST(WheelFollowMonitor, ABlockedWheelIsReportedOnceAfterTheHold) {
  const double t = first_report_s([](double) { return 0.0; });
  EXPECT_GE(t, 3.0) << "not before the command has stood 3 s";
  EXPECT_LT(t, 3.1);
  control::WheelFollowMonitor monitor;
  int reports = 0;
  for (int i = 0; i < 300; ++i)
    reports += !monitor.update(0.0656, 2.6, -2.6, 0.0, -2.6).empty();  // the left wheel blocked, turning
  EXPECT_EQ(reports, 1) << "once an episode";
  EXPECT_TRUE(monitor.failing());
  for (int i = 0; i < 10; ++i)
    monitor.update(0.0656, 0.0, 0.0, 0.0, 0.0);  // stopped: the episode ends
  EXPECT_FALSE(monitor.failing());
  for (int i = 0; i < 60; ++i)
    reports += !monitor.update(0.0656, 2.6, -2.6, 0.0, -2.6).empty();
  EXPECT_EQ(reports, 2) << "a new episode is reported again";
}

TEST(WheelFollowMonitor, AnOscillationAboutZeroIsNotFollowing) {
  // Kc 255, Ki 0 in the simulated robot: the wheels swing ±0.4 rad/s about zero with a period of about 4 s
  // under a 2.6 rad/s command (session log of the operator tryout).
  const double t = first_report_s([](double at_s) { return 0.4 * std::sin(2 * M_PI * at_s / 4.0); });
  EXPECT_GE(t, 3.0);
  EXPECT_LT(t, 4.0);
  // Reversing: the new direction's hold starts again.
  control::WheelFollowMonitor monitor;
  for (int i = 0; i < 40; ++i)  // 2.6 s forward, following
    EXPECT_TRUE(monitor.update(0.0656, 2.6, 2.6, 2.6, 2.6).empty());
  for (int i = 0; i < 40; ++i)  // then reverse, the wheels still slowing from forward: no verdict yet
    EXPECT_TRUE(monitor.update(0.0656, -2.6, -2.6, 2.6 - 0.2 * i, 2.6 - 0.2 * i).empty());
}

// Review: the thesis' gains (Kc 2, Ki 1) reversing slowly after full speed reach 33–37 % of the command as
// the hold ends, 30 % with 100 ms of telemetry latency. At a quarter of the command the wheels still follow.
TEST(WheelFollowMonitor, AQuarterOfTheCommandAfterAReversalIsStillFollowing) {
  control::WheelFollowMonitor monitor;
  const double dt = 0.0656;
  for (int i = 0; i < 60; ++i)  // 4 s at full speed, following
    EXPECT_TRUE(monitor.update(dt, 2.6, 2.6, 2.6, 2.6).empty());
  int reports = 0;
  for (int i = 0; i < 150; ++i)  // 10 s of a slow reverse, the wheels at a quarter of it
    reports += !monitor.update(dt, -0.54, -0.54, -0.135, -0.135).empty();
  EXPECT_EQ(reports, 0);
  for (int i = 0; i < 150; ++i)  // at a tenth: not following
    reports += !monitor.update(dt, -0.54, -0.54, -0.054, -0.054).empty();
  EXPECT_EQ(reports, 1);
}

// Integrator tryout: a board that ignored <S> turned its wheels at 1 rad/s under a zero command, unsaid. Told
// to stop for 3 s and still turning: said once an episode, and remembered; a brake from full speed is no
// such thing, nor a robot pushed with its drivers off.
TEST(WheelFollowMonitor, WheelsTurningWithNoCommandAreReportedOnce) {
  const double dt = 0.0656;
  control::WheelFollowMonitor monitor;
  int reports = 0;
  double first_s = NAN;
  for (int i = 1; i <= 150; ++i)
    if (!monitor.update(dt, 0.0, 0.0, 1.0, 1.0).empty() && reports++ == 0) first_s = i * dt;
  EXPECT_EQ(reports, 1);
  EXPECT_GE(first_s, 3.0);
  EXPECT_LT(first_s, 3.1);
  EXPECT_TRUE(monitor.uncommanded());
  monitor.reset();
  EXPECT_TRUE(monitor.uncommanded()) << "the session had it";
  // A stop from 2.6 rad/s, braked to rest in 1.2 s
  control::WheelFollowMonitor braking;
  for (int i = 0; i < 60; ++i)
    braking.update(dt, 2.6, 2.6, 2.6, 2.6);
  for (int i = 1; i <= 150; ++i) {
    const double speed = std::max(0.0, 2.6 * (1 - i * dt / 1.2));
    EXPECT_EQ(braking.update(dt, 0.0, 0.0, speed, speed), "") << i * dt << " s into the stop";
  }
  EXPECT_FALSE(braking.uncommanded());
  // The thesis' gains slow a wheel for seconds (review: 2.5 to 0.64 rad/s over the first 3 s, reported)
  control::WheelFollowMonitor slow;
  for (int i = 0; i < 60; ++i)
    slow.update(dt, 2.5, 2.5, 2.5, 2.5);
  for (int i = 1; i <= 300; ++i) {
    const double speed = 2.5 * std::exp(-i * dt / 2.2);
    EXPECT_EQ(slow.update(dt, 0.0, 0.0, speed, speed), "") << i * dt << " s into the stop";
  }
  EXPECT_FALSE(slow.uncommanded());
  // Pushed by hand, the drivers off
  control::WheelFollowMonitor pushed;
  for (int i = 0; i < 150; ++i)
    EXPECT_EQ(pushed.update(dt, 0.0, 0.0, 1.0, 1.0, /*drivers_on=*/false), "");
  EXPECT_FALSE(pushed.uncommanded());
}

// A gap in the telemetry (a cut link, a board reset) is no evidence of the wheels: the board's watchdog
// stopped them while the host could not hear it, and the first sample after the gap, at rest under a
// command that stood all along, would read as three seconds of not following. The hold starts again.
TEST(WheelFollowMonitor, AGapInTheTelemetryStartsTheHoldAgain) {
  control::WheelFollowMonitor monitor;
  const double dt = 0.0656;
  for (int i = 0; i < 30; ++i)  // 2 s driving, following
    EXPECT_TRUE(monitor.update(dt, 2.6, 2.6, 2.6, 2.6).empty());
  EXPECT_TRUE(monitor.update(3.0, 2.6, 2.6, 0.0, 0.0).empty()) << "3 s without telemetry, then at rest";
  int reports = 0, samples = 0;
  for (; samples < 60 && !reports; ++samples)  // then still at rest: reported after a new hold of 3 s
    reports += !monitor.update(dt, 2.6, 2.6, 0.0, 0.0).empty();
  EXPECT_EQ(reports, 1);
  EXPECT_GE(samples * dt, 3.0);
  EXPECT_LT(samples * dt, 3.1);
}

// The approach guard by hand: turning away from the line is cut linearly over the last 0.09 rad before the
// 0.26 rad (15°) limit, turning back never.
TEST(ApproachGuard, CutsOnlyTheTurnAwayNearTheLimit) {
  EXPECT_DOUBLE_EQ(control::bound_approach(0.5, 0.0), 0.5);
  EXPECT_DOUBLE_EQ(control::bound_approach(0.5, 0.10), 0.5);                    // room ≥ the ramp
  EXPECT_NEAR(control::bound_approach(0.5, 0.215), 0.5 * 0.045 / 0.09, 1e-12);  // half the ramp left
  EXPECT_DOUBLE_EQ(control::bound_approach(0.5, 0.30), 0.0);                    // past the limit
  EXPECT_DOUBLE_EQ(control::bound_approach(-0.5, 0.30), -0.5);                  // turning back
  EXPECT_DOUBLE_EQ(control::bound_approach(-0.5, -0.30), 0.0);                  // the mirror case
}

// Random odometry errors are random walks: the filter's uncertainty after a distance does not depend on how
// finely the odometry is sampled, and it grows with distance and with turning.
TEST(PoseFilter, UncertaintyGrowsWithDistanceAndTurningWhateverTheStep) {
  const auto sigma_after = [](int steps, double metres, double radians) {
    fusion::PoseFilter filter;
    filter.reset(0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity() * 1e-8);
    for (int i = 1; i <= steps; ++i)
      filter.predict(i * 1000, metres / steps, radians / steps);
    const auto& c = filter.state().covariance;
    return std::make_pair(std::sqrt(c(0, 0)), std::sqrt(c(2, 2)));
  };
  const auto coarse = sigma_after(10, 1.0, 0.0), fine = sigma_after(1000, 1.0, 0.0);
  EXPECT_NEAR(fine.second, coarse.second, 0.05 * coarse.second) << "the step size does not matter";
  EXPECT_GT(fine.second, 0.006) << "at least the per-metre heading noise after 1 m";
  const auto far = sigma_after(1000, 4.0, 0.0);
  EXPECT_GT(far.first, 3 * fine.first) << "σx grows faster than linearly with distance (heading error)";
  const auto turned = sigma_after(1000, 0.0, 3.0);
  EXPECT_GT(turned.second, 0.01 * std::sqrt(3.0) * 0.99) << "turning in place adds heading noise";
}

TEST(Navigator, EmptyBatteryStopsAndRefusesStart) {
  control::Navigator nav;
  control::NavigatorInputs in;
  std::string reason;
  in.pose_valid = true;
  in.last_vision_us = in.now_us = 1'000'000;
  ASSERT_TRUE(nav.start(in, reason));
  in.battery_empty = true;
  EXPECT_FALSE(nav.step(in).drive);
  EXPECT_EQ(nav.mode(), control::Mode::kManual);
  EXPECT_FALSE(nav.start(in, reason));
  EXPECT_NE(reason.find("battery"), std::string::npos);
  nav.stop();
  EXPECT_EQ(nav.mode(), control::Mode::kManual);
}

TEST(Odometry, EncoderCountsToPoseByHand) {
  odometry::EncoderOdometry odo;
  odo.update(0, 0);
  // 33 536 counts = one wheel revolution = 2π·0.088 m on each wheel: straight ahead.
  odo.update(33536, 33536);
  EXPECT_NEAR(odo.pose().y_m, 2 * M_PI * 0.088, 1e-9);
  EXPECT_NEAR(odo.pose().x_m, 0.0, 1e-12);
  // Right wheel only, a quarter turn of the wheel: Δθ = Δu_r/(2b) (eq. 4.92), to the left.
  odometry::EncoderOdometry turn;
  turn.update(0, 0);
  turn.update(0, 33536 / 4);
  EXPECT_NEAR(turn.pose().heading_rad, 0.25 * 2 * M_PI * 0.088 / (2 * 0.2064), 1e-9);
  EXPECT_LT(turn.pose().x_m, 0.0);  // moved to the left
}

TEST(Odometry, VelocityIntegrationOnAnArc) {
  odometry::VelocityOdometry odo;
  // ω = r(φ̇_r − φ̇_l)/(2b), v = r(φ̇_r + φ̇_l)/2; a quarter circle of radius v/ω ends at (−R, R).
  const double left = 1.0, right = 2.0;
  const double v = 0.088 * 1.5, omega = 0.088 * 1.0 / (2 * 0.2064), R = v / omega;
  odo.update(left, right, (M_PI / 2) / omega);
  EXPECT_NEAR(odo.pose().heading_rad, M_PI / 2, 1e-9);
  EXPECT_NEAR(odo.pose().x_m, -R, 1e-9);
  EXPECT_NEAR(odo.pose().y_m, R, 1e-9);
}

// A vision pose applied late at its capture time gives the pose a scheme applying it on time has, for either
// odometry (both are rigid-motion equivariant: turning the start turns every later step with it).
TEST(Odometry, AVisionPoseCarriedFromItsCaptureEqualsOneAppliedOnTime) {
  using odometry::FusionScheme;
  using odometry::VisionTime;
  using odometry::VisionUse;
  for (const bool from_encoders : {true, false})
    for (const VisionUse use : {VisionUse::kHeading, VisionUse::kHeadingAndLateral}) {
      FusionScheme on_time("on time", from_encoders, use, {}, VisionTime::kArrival);
      FusionScheme late("late", from_encoders, use, {}, VisionTime::kCapture);
      FusionScheme stale("stale", from_encoders, use, {}, VisionTime::kArrival);
      for (FusionScheme* s : {&on_time, &late, &stale})
        s->reset({0.05, 0.0, 0.02});  // a wrong start
      std::int32_t left = 0, right = 0;
      std::uint64_t capture_us = 0;
      double stale_heading_gap_rad = 0.0;
      for (int k = 0; k <= 40; ++k) {  // 66 ms samples along an S-bend
        const std::uint64_t t = 1000 + std::uint64_t(k) * 66000;
        const double left_radps = 2.0 + 0.4 * std::sin(0.3 * k), right_radps = 2.0 - 0.3 * std::cos(0.2 * k);
        left += std::int32_t(std::lround(left_radps * 0.066 * 33536 / (2 * M_PI)));
        right += std::int32_t(std::lround(right_radps * 0.066 * 33536 / (2 * M_PI)));
        for (FusionScheme* s : {&on_time, &late, &stale})
          s->on_telemetry(left, right, left_radps, right_radps, 0.066, t);
        if (k == 12) {
          capture_us = t;
          on_time.on_vision(-0.01, 0.003, 0);  // the frame of this instant, on time
        }
        if (k == 20) {  // the same frame, 8 samples late
          late.on_vision(-0.01, 0.003, capture_us);
          stale.on_vision(-0.01, 0.003, capture_us);
        }
        if (k == 29) stale_heading_gap_rad = std::abs(stale.pose().heading_rad - on_time.pose().heading_rad);
        if (k == 30) {  // and one more, each at its capture
          on_time.on_vision(0.004, -0.002, 0);
          late.on_vision(0.004, -0.002, t);
          stale.on_vision(0.004, -0.002, t);
        }
      }
      EXPECT_NEAR(late.pose().x_m, on_time.pose().x_m, 1e-9) << from_encoders;
      EXPECT_NEAR(late.pose().y_m, on_time.pose().y_m, 1e-9) << from_encoders;
      EXPECT_NEAR(late.pose().heading_rad, on_time.pose().heading_rad, 1e-12) << from_encoders;
      // The same frame applied when it arrived, as the thesis' log had it, loses the turn between capture and
      // arrival (8 samples of an S-bend).
      EXPECT_GT(stale_heading_gap_rad, 0.01) << from_encoders;
    }
}

// Review: two frames captured within one telemetry interval (a camera faster than the telemetry), the second
// interpolated from the first's correction, not counted twice; and near ±180° the interpolation wraps.
TEST(Odometry, TwoCapturesInOneTelemetryIntervalEachCountOnce) {
  using odometry::FusionScheme;
  for (const double heading : {0.0, M_PI - 0.001}) {
    FusionScheme scheme("late", false, odometry::VisionUse::kHeadingAndLateral, {},
                        odometry::VisionTime::kCapture);
    scheme.reset({0.0, 0.0, heading});
    for (int k = 0; k <= 10; ++k)
      scheme.on_telemetry(0, 0, 2.0, 2.0, 0.066, 1000 + std::uint64_t(k) * 66000);
    // Both captured between the samples at 1000 + 5·66000 and 1000 + 6·66000 µs; straight ahead, so the
    // odometry since only moves along the heading and x stays the last frame's.
    // Near 180° the frames give the heading a turn round (−180° + 0.06°), as an estimator may.
    const double seen = heading == 0.0 ? heading : heading - 2 * M_PI;
    scheme.on_vision(seen, 0.10, 1000 + 5 * 66000 + 20000);
    scheme.on_vision(seen, 0.20, 1000 + 5 * 66000 + 40000);
    EXPECT_NEAR(scheme.pose().x_m, 0.20, 1e-3) << heading;
    EXPECT_NEAR(std::remainder(scheme.pose().heading_rad - heading, 2 * M_PI), 0.0, 1e-9) << heading;
  }
}

// carried_onto by hand: a pose 1 m ahead of the odometry's pose then, the correction a quarter turn left
// about it, lands 1 m to the left of the corrected pose.
TEST(Odometry, CarriedOntoIsARigidMotionAboutThePoseThen) {
  const odometry::Pose2 then{0.0, 0.0, 0.0}, corrected{0.1, 0.0, M_PI / 2}, ahead{0.0, 1.0, 0.0};
  const odometry::Pose2 moved = odometry::carried_onto(ahead, then, corrected);
  EXPECT_NEAR(moved.x_m, 0.1 - 1.0, 1e-12);
  EXPECT_NEAR(moved.y_m, 0.0, 1e-12);
  EXPECT_NEAR(moved.heading_rad, M_PI / 2, 1e-12);
}

TEST(PoseFilter, DelayedMeasurementsAreAppliedAtTheirCaptureTime) {
  // GIVEN odometry that believes it drives straight while the vehicle turns 0.005 rad per metre
  fusion::PoseFilter filter;
  filter.reset(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-6, 1e-6, 1e-6).asDiagonal().toDenseMatrix());
  const double step_m = 0.015, bias = 0.005;
  double true_heading = 0, true_x = 0;
  std::vector<std::pair<std::uint64_t, std::pair<double, double>>> captured;
  for (int k = 1; k <= 900; ++k) {  // 13.5 m in 66 ms steps
    const std::uint64_t t = std::uint64_t(k) * 66000;
    true_heading += bias * step_m;
    true_x += -step_m * std::sin(true_heading);
    filter.predict(t, step_m, 0.0);
    if (k % 8 == 0) captured.push_back({t, {true_heading, true_x}});
    // Each frame arrives 0.5 s (8 steps) after its capture.
    if (!captured.empty() && t >= captured.front().first + 500000) {
      EXPECT_EQ(filter.correct(captured.front().first, captured.front().second.first,
                               captured.front().second.second),
                fusion::PoseFilter::Update::kApplied);
      captured.erase(captured.begin());
    }
  }
  // THEN the filter has learnt the bias and predicts through the latency without lag
  EXPECT_NEAR(filter.state().mean(3), bias, 0.001);
  EXPECT_NEAR(filter.state().mean(2), true_heading, 0.3 * kDeg);
  EXPECT_NEAR(filter.state().mean(0), true_x, 0.01);
  EXPECT_LT(std::sqrt(filter.state().covariance(0, 0)), 0.02);
  // AND an outlier is gated, not applied
  const auto before = filter.state().mean;
  EXPECT_EQ(filter.correct(filter.state().stamp_us, 0.5, 1.0), fusion::PoseFilter::Update::kGated);
  EXPECT_TRUE(filter.state().mean.isApprox(before));
  EXPECT_EQ(filter.gated(), 1u);
  EXPECT_EQ(filter.correct(1, 0, 0), fusion::PoseFilter::Update::kTooOld);
}

// A robot standing still, frames at 30 Hz, the odometry's heading step every 66 ms: `frame(t)` gives each
// frame's (θ, x), and the filter's answer to each is counted.
struct StandingRun {
  fusion::PoseFilter filter;
  std::uint64_t t = 0;
  std::uint64_t frame_period_us = 33000;  // 30 Hz; 495000 for about the thesis' 2 Hz
  int gated = 0, applied = 0, relocalised = 0;
  std::uint64_t relocalised_at_us = 0;
  explicit StandingRun(std::uint64_t period_us = 33000) : frame_period_us(period_us) {
    filter.reset(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal().toDenseMatrix());
  }
  template <class Frame>
  void run_to(std::uint64_t end_us, Frame frame) {
    for (; t < end_us; t += 11000) {  // steps of 11 ms: telemetry every 66, a frame every period
      if (t % 66000 == 0) filter.predict(t, 0.0, 0.0);
      if (t % frame_period_us != 0) continue;
      const std::pair<double, double> z = frame(t);
      switch (filter.correct(filter.state().stamp_us, z.first, z.second)) {
        case fusion::PoseFilter::Update::kApplied:
          ++applied;
          break;
        case fusion::PoseFilter::Update::kGated:
          ++gated;
          break;
        case fusion::PoseFilter::Update::kRelocalised:
          ++relocalised;
          relocalised_at_us = t;
          break;
        case fusion::PoseFilter::Update::kTooOld:
          ADD_FAILURE() << "too old at " << t;
          break;
      }
    }
  }
};

// GIVEN a robot lifted and set down 0.3 m to the side and turned 10° (the wheels never turned) WHEN its
// frames say so THEN the filter gates them for a second, then rests on them, once, and says how far it
// jumped.
TEST(PoseFilter, ARobotMovedByHandIsFoundAgainFromFramesThatAgree) {
  StandingRun run;
  run.run_to(1000000, [](std::uint64_t) { return std::make_pair(0.0, 0.0); });
  ASSERT_EQ(run.gated, 0);
  run.run_to(4000000, [](std::uint64_t) { return std::make_pair(10 * kDeg, 0.3); });
  EXPECT_EQ(run.relocalised, 1);
  EXPECT_EQ(run.filter.relocalised(), 1u);
  // the first gated frame at 1.023 s starts the run; two seconds later it is found again
  EXPECT_NEAR(run.relocalised_at_us * 1e-6, 3.0, 0.05);
  EXPECT_EQ(run.gated, int(run.filter.gated()));
  EXPECT_NEAR(run.filter.state().mean(0), 0.3, 0.005);
  EXPECT_NEAR(run.filter.state().mean(2), 10 * kDeg, 0.2 * kDeg);
  EXPECT_NEAR(run.filter.last_jump()(0), 0.3, 0.005);
  EXPECT_NEAR(run.filter.last_jump()(2), 10 * kDeg, 0.2 * kDeg);
  EXPECT_EQ(run.filter.disputed_since_us(), 0u) << "the dispute is over";
  EXPECT_GT(run.applied, 20) << "the frames after it are taken";
  EXPECT_GE(std::sqrt(run.filter.state().covariance(1, 1)), 0.3) << "y, unseen, may have moved as far";
}

// Pseudo-random normal numbers for the noisy runs: the same every run (a test must not flake).
struct Noise {
  std::uint64_t state = 12345;
  double uniform() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / double(1ull << 53);
  }
  double normal() { return std::sqrt(-2 * std::log(1 - uniform())) * std::cos(2 * M_PI * uniform()); }
};

// GIVEN the move at the thesis' 2 Hz, and at 30 Hz with a webcam's noise (σ 5 mm, 0.2°) and one frame in five
// an outlier 0.2 m off THEN it is found again, once (review: one outlier in 31 frames restarted the run).
TEST(PoseFilter, ARobotMovedByHandIsFoundAgainAt2HzAndThroughNoiseAndOutliers) {
  StandingRun slow(495000);
  slow.run_to(1000000, [](std::uint64_t) { return std::make_pair(0.0, 0.0); });
  slow.run_to(6000000, [](std::uint64_t) { return std::make_pair(10 * kDeg, 0.3); });
  EXPECT_EQ(slow.relocalised, 1);
  EXPECT_NEAR(slow.filter.state().mean(0), 0.3, 0.005);
  // At 2 Hz with the webcam's noise the slope stays unknown longer: found, later.
  StandingRun slow_noisy(495000);
  Noise slow_noise;
  const auto slow_seen = [&](double heading_rad, double lateral_m) {
    return std::make_pair(heading_rad + 0.2 * kDeg * slow_noise.normal(),
                          lateral_m + 0.005 * slow_noise.normal());
  };
  slow_noisy.run_to(1000000, [&](std::uint64_t) { return slow_seen(0.0, 0.0); });
  slow_noisy.run_to(12000000, [&](std::uint64_t) { return slow_seen(10 * kDeg, 0.3); });
  EXPECT_EQ(slow_noisy.relocalised, 1);
  EXPECT_NEAR(slow_noisy.filter.state().mean(0), 0.3, 0.01);
  std::printf("2 Hz with noise: found %.1f s after the move\n", slow_noisy.relocalised_at_us * 1e-6 - 1.0);

  StandingRun noisy;
  Noise noise;
  int frame = 0;
  const auto seen = [&](double heading_rad, double lateral_m) {
    if (++frame % 5 == 0) return std::make_pair(heading_rad, lateral_m + 0.2);
    return std::make_pair(heading_rad + 0.2 * kDeg * noise.normal(), lateral_m + 0.005 * noise.normal());
  };
  noisy.run_to(1000000, [&](std::uint64_t) { return seen(0.0, 0.0); });
  const int relocalised_before = noisy.relocalised;
  noisy.run_to(8000000, [&](std::uint64_t) { return seen(10 * kDeg, 0.3); });
  EXPECT_EQ(noisy.relocalised - relocalised_before, 1);
  EXPECT_NEAR(noisy.filter.state().mean(0), 0.3, 0.01);
  EXPECT_LT(noisy.relocalised_at_us, 4000000u) << "found within 3 s of the move";
}

// GIVEN an estimator's outliers: every third frame far off, each elsewhere, for 3 s, and a run of wrong
// frames that disagree with each other THEN the filter takes the good frames and never moves to the outliers.
TEST(PoseFilter, OutliersThatDisagreeWithEachOtherNeverMoveIt) {
  StandingRun run;
  int frame = 0;
  run.run_to(3000000, [&](std::uint64_t) {
    ++frame;
    if (frame % 3) return std::make_pair(0.0, 0.0);
    return std::make_pair((frame % 2 ? 5.0 : -4.0) * kDeg, 0.1 * (frame % 7) - 0.3);
  });
  run.run_to(6000000, [&](std::uint64_t) {
    ++frame;
    return std::make_pair(((frame * 37) % 11 - 5.0) * kDeg, 0.05 * ((frame * 13) % 9) + 0.1);
  });
  EXPECT_EQ(run.relocalised, 0);
  EXPECT_NEAR(run.filter.state().mean(0), 0.0, 0.005);
  EXPECT_NEAR(run.filter.state().mean(2), 0.0, 0.2 * kDeg);
  EXPECT_GT(run.filter.disputed_since_us(), 0u) << "the last frames were all gated";
}

// GIVEN a camera whose error grows, 9 mm of lateral position a second (a bracket turning slowly: each frame
// passes a second track's gate, a little further off than the last) THEN the filter never moves to it.
// Also at the thesis' 2 Hz, and at 30 Hz with a webcam's noise (review: at 1 s with the halves' means, both
// passed).
TEST(PoseFilter, ACameraDriftingOffIsNeverTakenForARobotMoved) {
  for (const std::uint64_t period_us : {33000u, 495000u})
    for (const double noise_scale : {0.0, 1.0}) {
      StandingRun run(period_us);
      Noise noise;
      const auto drifting = [&](std::uint64_t t) {
        const double s = t < 1000000 ? 0.0 : (t - 1000000) * 1e-6;
        return std::make_pair(0.1 * kDeg * s + noise_scale * 0.2 * kDeg * noise.normal(),
                              (t < 1000000 ? 0.0 : 0.02 + 0.009 * s) + noise_scale * 0.005 * noise.normal());
      };
      run.run_to(8000000, drifting);
      EXPECT_EQ(run.relocalised, 0) << period_us << " µs, noise " << noise_scale;
      EXPECT_NEAR(run.filter.state().mean(0), 0.0, 0.01) << period_us << " µs, noise " << noise_scale;
    }
}

// A frame may arrive up to history_s after its capture: 4 s is taken (--latency allows 5).
TEST(PoseFilter, AFrameFourSecondsLateIsApplied) {
  fusion::PoseFilter filter;
  filter.reset(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal().toDenseMatrix());
  for (std::uint64_t t = 66000; t <= 8000000; t += 66000)
    filter.predict(t, 0.0, 0.0);
  EXPECT_EQ(filter.correct(filter.state().stamp_us - 4000000, 0.0, 0.004),
            fusion::PoseFilter::Update::kApplied);
  EXPECT_EQ(filter.correct(0, 0.0, 0.0), fusion::PoseFilter::Update::kTooOld);
}

// GIVEN a robot driving at 0.2 m/s with frames captured 0.5 s before they arrive, pushed 0.2 m aside THEN the
// restart is made at each frame's capture and the odometry since is replayed: x is the frames', and y the
// odometry's, no step back.
TEST(PoseFilter, ARestartIsMadeAtTheCaptureAndTheOdometrySinceReplayed) {
  fusion::PoseFilter filter;
  filter.reset(0, Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal().toDenseMatrix());
  std::vector<std::uint64_t> captures;
  int relocalised = 0;
  double travelled_m = 0;
  for (std::uint64_t t = 66000; t <= 6000000; t += 66000) {
    filter.predict(t, 0.2 * 0.066, 0.0);
    travelled_m += 0.2 * 0.066;
    if (t % (4 * 66000) == 0) captures.push_back(t);
    if (!captures.empty() && t >= captures.front() + 500000) {
      const double true_x = captures.front() >= 2000000 ? 0.2 : 0.0;
      relocalised +=
          filter.correct(captures.front(), 0.0, true_x) == fusion::PoseFilter::Update::kRelocalised;
      captures.erase(captures.begin());
    }
  }
  EXPECT_EQ(relocalised, 1);
  EXPECT_NEAR(filter.state().mean(0), 0.2, 0.005);
  EXPECT_NEAR(filter.state().mean(1), travelled_m, 0.005);
  EXPECT_NEAR(filter.last_jump()(1), 0.0, 1e-6) << "y is the odometry's";
}

}  // namespace
}  // namespace aumer

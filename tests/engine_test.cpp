// One engine for every loop: stalls caught up on in bounded steps, and `aumer sim` and the headless console
// commanding the wheels through the same Engine::step.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

#include "app/sim/sim_experiment.h"
#include "core/sim/world.h"
#include "firmware/host/pty_firmware.h"
#include "tests/sim_rig.h"
#include "tests/support.h"

namespace aumer {
namespace {

namespace fs = std::filesystem;

// The motor's top speed at the full 12.8 V of a charged battery, no load: e/k_e through the gear (rad/s).
double no_load_wheel_speed_radps() {
  const model::DriveTrainParams p;
  return 12.8 / p.back_emf_constant / p.gear_ratio;
}

// GIVEN two simulated cameras on one moving pose, one drawing at the exposure and one handing its frames to
// the lockstep robot's RenderThread, both unplugged for a while WHEN both are captured millisecond by
// millisecond, the second told to finish what has arrived THEN they deliver the same frames at the same
// times, pixel for pixel: the pose, effects and seed are the exposure's, not the drawing's. At 100 ms of
// latency (three frames in flight) the frames after the first go to the thread; at 20 ms none does (no
// earlier frame is in flight at an exposure).
TEST(LockstepCamera, FramesDrawnOnTheRenderThreadAreTheFramesOfTheExposure) {
  const app::AumerConfig config;
  for (const double latency_s : {0.1, 0.02}) {
    app::SimSetup setup = app::SimSetup::from(config);
    setup.camera.latency_s = latency_s;
    std::uint64_t now_us = 0;
    const auto pose_at = [&now_us] {
      sim::CameraPoseInWorld pose;
      pose.x_m = 0.05 * std::sin(now_us * 1e-6);
      pose.y_m = 0.4 * now_us * 1e-6;  // 0.4 m/s along the corridor: each frame differs from the last
      pose.yaw_rad = 0.02 * std::cos(now_us * 1e-6);
      pose.elevation_rad = 0.01;
      return pose;
    };
    hal::SimCamera at_exposure(config.camera, setup.scene, setup.camera, pose_at, 7);
    hal::SimCamera on_thread(config.camera, setup.scene, setup.camera, pose_at, 7);
    app::RenderThread render_thread;
    int handed_off = 0;
    on_thread.render_with([&](std::function<cv::Mat()> job) {
      ++handed_off;
      return render_thread.run(std::move(job));
    });
    std::string error;
    ASSERT_TRUE(at_exposure.open(error)) << error;
    ASSERT_TRUE(on_thread.open(error)) << error;
    int frames = 0;
    for (now_us = 1000; now_us <= 1000000; now_us += 1000) {
      const bool unplugged = now_us >= 500'000 && now_us < 600'000;  // frames in flight are dropped
      at_exposure.set_unplugged(unplugged);
      on_thread.set_unplugged(unplugged);
      at_exposure.capture_until(now_us);
      on_thread.capture_until(now_us);
      on_thread.finish_arrived(now_us);
      std::optional<hal::CameraFrame> a = at_exposure.grab(now_us), b = on_thread.grab(now_us);
      ASSERT_EQ(a.has_value(), b.has_value()) << "at " << now_us << " µs, latency " << latency_s << " s";
      if (!a) continue;
      ++frames;
      EXPECT_EQ(a->capture_us, b->capture_us);
      EXPECT_EQ(a->sequence, b->sequence);
      ASSERT_EQ(a->gray.size(), b->gray.size());
      EXPECT_EQ(cv::norm(a->gray, b->gray, cv::NORM_INF), 0.0) << "frame " << a->sequence;
    }
    EXPECT_GE(frames, 20) << "latency " << latency_s << " s";
    if (latency_s > 0.05)
      EXPECT_GE(handed_off, frames - 2);  // the first after a start (and after the unplug) is drawn here
    else
      EXPECT_EQ(handed_off, 0);
  }
}

// GIVEN a simulated camera at 240 Hz read every 10 ms (a control loop slower than the camera) WHEN frames
// are grabbed THEN each grab gives the newest frame that has arrived, the older ones counted as dropped, and
// no backlog builds (a CLI audit: one frame a step, the poses 2.8 s old after a 2 m run, and the run lost its
// features).
TEST(LockstepCamera, AReaderSlowerThanTheCameraGetsTheNewestFrame) {
  const app::AumerConfig config;
  app::SimSetup setup = app::SimSetup::from(config);
  setup.camera.rate_hz = 240;
  setup.camera.latency_s = 0.02;
  std::uint64_t now_us = 0;
  hal::SimCamera camera(config.camera, setup.scene, setup.camera, [&now_us] {
    sim::CameraPoseInWorld pose;
    pose.y_m = 0.2 * now_us * 1e-6;
    return pose;
  });
  std::string error;
  ASSERT_TRUE(camera.open(error)) << error;
  int frames = 0;
  std::uint64_t last_sequence = 0, oldest_age_us = 0;
  for (now_us = 1000; now_us <= 1'001'000; now_us += 10'000) {
    camera.capture_until(now_us);
    const auto frame = camera.grab(now_us);
    if (!frame) continue;
    if (frames++) {
      EXPECT_GT(frame->sequence, last_sequence);
    }
    last_sequence = frame->sequence;
    oldest_age_us = std::max(oldest_age_us, now_us - frame->capture_us);
  }
  EXPECT_GE(frames, 95) << "one frame a grab once the first has arrived";
  // The latency and at most one camera period (4.2 ms) more.
  EXPECT_LE(oldest_age_us, 20'000u + 4'200u);
  // 240 frames a second captured, 100 taken.
  EXPECT_GT(camera.dropped_frames(), 120u);
  EXPECT_EQ(camera.dropped_frames() + std::uint64_t(frames), last_sequence + 1)
      << "every frame up to the last taken is either taken or counted as dropped";
}

// GIVEN a drive at 0.94 rad/s WHEN the world is handed a 1.2 s gap in one call THEN it integrates it in 1 ms
// steps: the wheels stay below the motor's top speed, and the stall is counted.
TEST(World, AGapIsIntegratedInBoundedSubsteps) {
  sim::World world;
  sim::BridgeOutput bridge;
  bridge.enabled = true;
  bridge.duty[0] = bridge.duty[1] = 80;  // ≈ 4 V: about 0.94 rad/s at the wheel
  for (int i = 0; i < 2000; ++i)
    world.advance(1e-3, bridge);
  const double before = world.drive_train().left_speed_radps();
  EXPECT_EQ(world.stalls(), 0u);
  world.advance(1.2, bridge);
  EXPECT_NEAR(world.drive_train().left_speed_radps(), before, 0.02) << "steady speed, not a blow-up";
  EXPECT_LT(world.drive_train().left_speed_radps(), no_load_wheel_speed_radps());
  EXPECT_EQ(world.stalls(), 1u);
  EXPECT_NEAR(world.longest_gap_s(), 1.2, 1e-12);
}

// GIVEN the engine driving autonomously on the simulated clock WHEN it stalls for 1 s (the world, the board
// and the camera go on; no engine step) THEN the board's watchdog brakes, the wheels never exceed the motor's
// top speed, the true pose moves continuously, and the engine resumes tracking afterwards.
TEST(EngineStall, OneSecondWithoutStepsKeepsThePhysicsBoundedAndThePoseContinuous) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  double max_speed = 0, max_jump_m = 0, max_turn_rad = 0;
  vision::VehiclePose previous = rig.pose();
  const auto advance_ms = [&](std::uint64_t to, bool engine_steps) {
    for (t += 1000; t <= to; t += 1000) {
      rig.advance_world(t);
      if (engine_steps && t % 10000 == 0) rig.engine.step(t);
      const auto& d = rig.robot.world().drive_train();
      max_speed = std::max({max_speed, std::abs(d.left_speed_radps()), std::abs(d.right_speed_radps())});
      const vision::VehiclePose p = rig.pose();
      max_jump_m = std::max(max_jump_m, std::hypot(p.x_m - previous.x_m, p.y_m - previous.y_m));
      max_turn_rad =
          std::max(max_turn_rad, std::abs(std::remainder(p.heading_rad - previous.heading_rad, 2 * M_PI)));
      previous = p;
    }
    t -= 1000;
  };
  advance_ms(t + 5000000, true);
  ASSERT_GT(rig.robot.world().drive_train().left_speed_radps(), 2.0) << "driving at 0.23 m/s";
  const double y_at_stall = rig.pose().y_m;
  advance_ms(t + 1000000, false);  // the engine is stalled for 1 s
  EXPECT_LT(std::abs(rig.robot.world().drive_train().left_speed_radps()), 0.2)
      << "the watchdog (0.5 s) braked the wheels";
  EXPECT_LT(rig.pose().y_m - y_at_stall, 0.23 * 0.7) << "it stopped within the watchdog time and the braking";
  advance_ms(t + 5000000, true);
  EXPECT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking) << rig.engine.snapshot().reason;
  EXPECT_GT(rig.robot.world().drive_train().left_speed_radps(), 2.0) << "it drives on after the stall";
  EXPECT_LT(max_speed, no_load_wheel_speed_radps());
  EXPECT_LT(max_jump_m, no_load_wheel_speed_radps() * 0.088 * 1e-3 * 1.01) << "no jump in one millisecond";
  EXPECT_LT(max_turn_rad, 0.002);
}

// The pty firmware driving both wheels at 0.94 rad/s for 2 s, its <S> renewed every 100 ms through the pty
// (the client's end, `fd`), on the caller's clock `t`.
class DrivingPtyFirmware : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    ASSERT_TRUE(firmware_.open("", error)) << error;
    fd_ = ::open(firmware_.device().c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    ASSERT_GE(fd_, 0);
    t_ = firmware::monotonic_us();
    write_frame("<E1>" + keep_);
    char drain[256];
    for (int ms = 0; ms < 2000; ++ms) {
      if (ms % 100 == 0 && ms > 0) write_frame(keep_);
      firmware_.tick(t_ += 1000);
      while (::read(fd_, drain, sizeof drain) > 0) {
      }
    }
  }
  void TearDown() override {
    if (fd_ >= 0) ::close(fd_);
  }
  void write_frame(const std::string& frame) {
    ASSERT_EQ(::write(fd_, frame.data(), frame.size()), ssize_t(frame.size()));
  }
  firmware::PtyFirmware firmware_;
  int fd_ = -1;
  std::uint64_t t_ = 0;
  const std::string keep_ = "<S03AC03AC>";  // 0.94 rad/s both wheels
};

// GIVEN the pty firmware driving at 0.94 rad/s WHEN its thread is stalled 1.2 s (one tick spans the gap) THEN
// the board's service and the physics run in 1 ms steps through it: the watchdog brakes, no blow-up.
TEST_F(DrivingPtyFirmware, AStalledTickIsCaughtUpInMillisecondSteps) {
  const model::DriveTrain& drive = firmware_.port().world().drive_train();
  ASSERT_NEAR(drive.left_speed_radps(), 0.94, 0.1);
  const vision::VehiclePose before = firmware_.port().world().true_pose();
  firmware_.tick(t_ += 1200000);
  EXPECT_LT(std::abs(drive.left_speed_radps()), 0.2) << "the watchdog acted inside the gap";
  EXPECT_LT(std::abs(drive.left_speed_radps()), no_load_wheel_speed_radps());
  const vision::VehiclePose after = firmware_.port().world().true_pose();
  EXPECT_LT(after.y_m - before.y_m, 0.94 * 0.088 * 0.8) << "at most the watchdog time at speed, then braking";
  EXPECT_LT(std::abs(after.heading_rad - before.heading_rad), 0.01) << "no heading jump";
  EXPECT_EQ(firmware_.port().world().stalls(), 1u) << "the stall is reported";
}

// Operator tryout: the firmware process paused (SIGSTOP) for 6 s while a frame sat in its pty, and the robot
// drove on 1.3 m: the frame, read at the resume, was stamped then, so the watchdog saw it fresh all through
// the gap. GIVEN the same drive WHEN a frame is queued as the thread stalls 1.2 s THEN the watchdog acts in
// the gap, and the frame drives only from the resume.
TEST_F(DrivingPtyFirmware, AFrameQueuedDuringAStallDoesNotHideItFromTheWatchdog) {
  const vision::VehiclePose before = firmware_.port().world().true_pose();
  write_frame(keep_);  // queued as the stall begins
  firmware_.tick(t_ += 1200000);
  const vision::VehiclePose after = firmware_.port().world().true_pose();
  EXPECT_EQ(firmware_.board().counters().watchdog_stops, 1u) << "the watchdog never saw the gap";
  EXPECT_LT(after.y_m - before.y_m, 0.94 * 0.088 * 0.8) << "at most the watchdog time at speed, then braking";
  for (int ms = 0; ms < 300; ++ms)
    firmware_.tick(t_ += 1000);
  EXPECT_GT(firmware_.port().world().drive_train().left_speed_radps(), 0.5)
      << "the frame drives from the resume";
}

// GIVEN the robot 0.55 m off the line WHEN autonomous driving starts THEN the approach guard holds the
// heading inside the view (the navigator's ±20° stop never trips) and the robot converges onto the line.
TEST(Approach, FromFarOffTheLineItConvergesWithoutLeavingTheView) {
  app::SimSetup setup = app::SimSetup::from(app::AumerConfig{});
  setup.start = {0.55, 0.0, 0.0};
  test::SimulatedRig rig(app::AumerConfig{}, setup);
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  double max_heading = 0;
  for (const std::uint64_t end = t + 40000000; t < end; t += 10000) {
    rig.step_to(t);
    max_heading = std::max(max_heading, std::abs(rig.pose().heading_rad));
    ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto) << rig.engine.snapshot().reason;
    ASSERT_NE(rig.engine.snapshot().auto_state, control::AutoState::kStopped) << rig.engine.snapshot().reason;
  }
  EXPECT_LT(max_heading * 180 / M_PI, 17.0) << "the approach stays well inside ±20°";
  EXPECT_GT(max_heading * 180 / M_PI, 8.0) << "and it does turn towards the line";
  EXPECT_LT(std::abs(rig.pose().x_m), 0.03) << "on the line after 9 m";
}

// GIVEN no frame reaches the estimator WHEN the robot drives 2 m on odometry THEN the filter's uncertainty
// grows with the distance (it was 1 mm after 80 s without vision before the fix).
TEST(Uncertainty, GrowsWithDistanceWithoutVision) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  rig.robot.camera().set_unplugged(true);
  for (int i = 0; i < 100; ++i)
    rig.step_to(t += 10000);
  const double sigma_start = rig.engine.snapshot().sigma_x_m;
  double sigma_at_half = 0;
  for (int i = 0; i < 1000; ++i) {
    rig.engine.set_manual(0.2, 0.0, t);
    rig.step_to(t += 10000);
    if (i == 500) sigma_at_half = rig.engine.snapshot().sigma_x_m;
  }
  const double sigma_end = rig.engine.snapshot().sigma_x_m;
  EXPECT_GT(rig.pose().y_m, 1.8);
  EXPECT_GT(sigma_at_half, sigma_start * 1.5);
  EXPECT_GT(sigma_end, sigma_at_half * 1.5) << sigma_start << " → " << sigma_at_half << " → " << sigma_end;
}

// A low-confidence answer is no answer: with `estimator.min_confidence: 1` (nothing the camera shows is that
// certain) the engine never takes a pose, and Start is refused; the default 0.5 takes one within a second.
TEST(Confidence, TheEngineTakesNoPoseFromALowConfidenceAnswer) {
  app::AumerConfig strict;
  strict.min_confidence = 1.0;
  test::SimulatedRig rig(strict, app::SimSetup::from(strict));
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  for (int i = 0; i < 200; ++i)
    rig.step_to(t += 10000);
  const auto& s = rig.engine.snapshot();
  EXPECT_GT(s.frames, 4u);
  EXPECT_EQ(s.frames_ok, 0u);
  EXPECT_EQ(s.frames_taken, 0u);
  EXPECT_EQ(s.last_taken_capture_us, 0u) << "no fix: the console says so";
  EXPECT_FALSE(s.pose_known);
  ASSERT_TRUE(s.estimate);
  EXPECT_NE(s.estimate->error.find("low confidence"), std::string::npos) << s.estimate->error;
  std::string reason;
  EXPECT_FALSE(rig.engine.start_auto(reason));
  // …and the refusal says what the estimator said of the last frame, not only that there is no pose
  EXPECT_EQ(reason.rfind("no pose", 0), 0u) << reason;
  EXPECT_NE(reason.find("(last frame: low confidence"), std::string::npos) << reason;

  test::SimulatedRig usual;
  usual.settle();
  EXPECT_TRUE(usual.engine.snapshot().pose_known);
  EXPECT_GT(usual.engine.snapshot().frames_taken, 0u);
  EXPECT_LE(usual.engine.snapshot().frames_taken, usual.engine.snapshot().frames_ok);
  EXPECT_EQ(usual.engine.snapshot().last_taken_capture_us, usual.engine.snapshot().frame_capture_us)
      << "the last frame was taken, and the console's fix age counts from it";
  ASSERT_TRUE(usual.engine.snapshot().estimate);
  EXPECT_GE(usual.engine.snapshot().estimate->confidence, 0.5);
}

// The simulated rig settled, then `steps` × 10 ms of autonomous driving; returns the time reached. A rig that
// could not open or start fails the test here (the caller asserts the mode it needs).
std::uint64_t drive_autonomously(test::SimulatedRig& rig, int steps) {
  std::uint64_t t = rig.settle();
  EXPECT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  EXPECT_TRUE(rig.engine.start_auto(reason)) << reason;
  for (int i = 0; i < steps; ++i)
    rig.step_to(t += 10000);
  return t;
}

// GIVEN autonomous driving WHEN the operator holds a drive input THEN manual driving takes over at once.
TEST(ManualOverride, AHeldArrowTakesOverFromAutonomousDriving) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  for (int i = 0; i < 100; ++i)
    rig.step_to(t += 10000);
  ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
  rig.engine.set_manual(-0.1, 0.0, t);  // the Down arrow
  rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kManual);
  EXPECT_DOUBLE_EQ(rig.engine.snapshot().cmd_v_mps, -0.1);
  bool said = false;
  for (const auto& e : rig.engine.snapshot().events)
    said |= e.text.find("manual driving took over") != std::string::npos;
  EXPECT_TRUE(said);
}

// Operator tryout: Left held, then F5, and autonomous driving steered right while Left was still held. A
// Start while a drive input is held is refused, saying why; released, Start works.
TEST(ManualOverride, StartIsRefusedWhileADriveInputIsHeld) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  rig.engine.set_manual(0.0, 0.4, t);  // the Left arrow, held
  rig.step_to(t += 10000);
  std::string reason;
  EXPECT_FALSE(rig.engine.start_auto(reason));
  EXPECT_EQ(reason, "a drive input is held (an arrow key, the mouse drive or the gamepad): release it first");
  rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kManual);
  EXPECT_GT(rig.engine.snapshot().cmd_omega_radps, 0.0) << "still the operator's turn";
  rig.engine.set_manual(0.0, 0.0, t);  // released
  for (int i = 0; i < 50; ++i)
    rig.step_to(t += 10000);
  EXPECT_TRUE(rig.engine.start_auto(reason)) << reason;
}

// GIVEN autonomous driving at the cruise WHEN the operator turns the motors off THEN the wheels are braked to
// rest first and the drivers are disabled then (operator tryout: <E0> at once let the robot coast 0.21 m in
// 2.1 s, against 0.04 m for Stop), saying so; the robot stops within Stop's distance; motors off at rest are
// off at once.
TEST(ManualOverride, MotorsTurnedOffWhileDrivingAreBrakedToRestFirst) {
  test::SimulatedRig rig;
  std::uint64_t t = drive_autonomously(rig, 300);
  ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
  ASSERT_GT(rig.engine.snapshot().cmd_v_mps, 0.2);
  const double y_off_m = rig.pose().y_m;
  const std::uint64_t off_us = t;
  rig.engine.clear_events();
  rig.engine.set_motors_enabled(false);
  std::vector<std::string> said;
  double y_at_disable_m = NAN, disabled_after_s = NAN;
  for (int i = 0; i < 300; ++i) {
    rig.step_to(t += 10000);
    for (const auto& e : rig.engine.snapshot().events) {
      said.push_back(e.text);
      if (e.text.rfind("motors: disabled", 0) == 0 && std::isnan(y_at_disable_m)) {
        y_at_disable_m = rig.pose().y_m;
        disabled_after_s = (t - off_us) * 1e-6;
      }
    }
    rig.engine.clear_events();
    EXPECT_EQ(rig.engine.snapshot().cmd_v_mps, 0.0);
  }
  const double coasted_m = rig.pose().y_m - y_off_m;
  std::printf("motors off at the cruise: disabled after %.2f s, %.3f m on (%.3f m at the disable)\n",
              disabled_after_s, coasted_m, y_at_disable_m - y_off_m);
  ASSERT_GE(said.size(), 3u);
  EXPECT_EQ(said[0], "autonomous: stopped: the motors were disabled");
  EXPECT_EQ(said[1], "motors: braking to rest before they are disabled");
  EXPECT_EQ(said[2].rfind("motors: disabled (the wheels at rest ", 0), 0u) << said[2];
  EXPECT_LT(disabled_after_s, 1.0);
  EXPECT_LT(coasted_m, 0.06) << "braked as Stop does";
  const auto& telemetry = rig.engine.snapshot().telemetry;
  ASSERT_TRUE(telemetry);
  EXPECT_LE(std::abs(telemetry->left_speed_mradps), 10) << "at rest";
  // At rest, off at once
  rig.engine.set_motors_enabled(true);
  rig.engine.clear_events();
  rig.engine.set_motors_enabled(false);
  ASSERT_FALSE(rig.engine.snapshot().events.empty());
  EXPECT_EQ(rig.engine.snapshot().events.back().text, "motors: disabled");
}

// GIVEN the motors turned off at the cruise WHEN they are turned off again while braking (a script's second
// "motors off"), or the engine is shut down at once, or the link goes down THEN the brake goes on: the second
// request changes nothing, the shutdown sets the configured watchdog again, and a lost link leaves the board
// to its watchdog's brake, no <E0> (review).
TEST(ManualOverride, MotorsOffAgainWhileBrakingKeepsTheBrake) {
  for (const char* what : {"again", "shutdown", "link"}) {
    test::SimulatedRig rig;
    std::uint64_t t = drive_autonomously(rig, 300);
    ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
    const double y_off_m = rig.pose().y_m;
    rig.engine.clear_events();
    rig.engine.set_motors_enabled(false);
    rig.step_to(t += 10000);
    std::vector<std::string> said;
    const std::string w = std::string(what);
    if (w == "again") rig.engine.set_motors_enabled(false);
    if (w == "shutdown") rig.engine.shutdown(t);
    if (w == "link") rig.robot.board().set_telemetry_cut(true);  // commands still reach the board
    const firmware::Board& board = rig.robot.board().board();
    bool enabled_when_left = false;
    for (int i = 0; i < 300; ++i) {
      rig.step_to(t += 10000);
      for (const auto& e : rig.engine.snapshot().events) {
        said.push_back(e.text);
        if (e.text.rfind("motors: the motor board's link went down while braking", 0) == 0)
          enabled_when_left = board.enabled();
      }
      rig.engine.clear_events();
    }
    const double moved_m = rig.pose().y_m - y_off_m;
    std::printf("motors off, then %s: %.3f m\n", what, moved_m);
    if (w != "shutdown") {
      EXPECT_LT(moved_m, 0.06) << what;
    }
    for (const auto& text : said)
      EXPECT_NE(text, "motors: disabled") << what << ": disabled at once, the brake cut";
    if (w == "link") {
      bool left_to_watchdog = false;
      for (const auto& text : said)
        left_to_watchdog |= text.rfind("motors: the motor board's link went down while braking", 0) == 0;
      EXPECT_TRUE(left_to_watchdog) << what;
      EXPECT_TRUE(enabled_when_left) << "no <E0> into a link that cannot be heard, while it brakes";
      EXPECT_LT(std::abs(board.measured_mradps(0)), 20) << "at rest";
    }
    if (w == "shutdown") {  // at once, by the API: off with the wheels turning, and said so
      bool said_turning = false;
      for (const auto& text : said)
        said_turning |= text.rfind("shutting down: motors off ", 0) == 0;
      EXPECT_TRUE(said_turning);
    }
  }
}

// Operator tryout: with the motors disabled a held arrow did nothing, and neither the screen nor the log said
// why. Now it is an event, once a hold; nothing moves; enabled again, the arrow drives.
TEST(ManualOverride, AnArrowHeldWithTheMotorsDisabledSaysWhyNothingMovesOnceAHold) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  rig.engine.set_motors_enabled(false);
  auto count_ignored = [&] {
    int n = 0;
    for (const auto& e : rig.engine.snapshot().events)
      n += e.text == "manual driving ignored: the motors are disabled";
    return n;
  };
  const double y0_m = rig.pose().y_m;
  for (int hold = 0; hold < 2; ++hold) {
    for (int i = 0; i < 100; ++i) {  // a second held (the lease refreshed every step, as a window does)
      rig.engine.set_manual(0.2, 0.0, t);
      rig.step_to(t += 10000);
      EXPECT_EQ(rig.engine.snapshot().cmd_v_mps, 0.0);
    }
    rig.engine.set_manual(0.0, 0.0, t);  // released
    for (int i = 0; i < 50; ++i)
      rig.step_to(t += 10000);
    EXPECT_EQ(count_ignored(), hold + 1) << "said once for each hold, not every step";
  }
  EXPECT_NEAR(rig.pose().y_m, y0_m, 1e-3) << "nothing moved";
  for (const auto& e : rig.engine.snapshot().events)  // <NS5> is expected with the drivers disabled
    EXPECT_EQ(e.text.find("motor board refused"), std::string::npos) << e.text;
  rig.engine.set_motors_enabled(true);
  for (int i = 0; i < 100; ++i) {
    rig.engine.set_manual(0.2, 0.0, t);
    rig.step_to(t += 10000);
  }
  EXPECT_DOUBLE_EQ(rig.engine.snapshot().cmd_v_mps, 0.2);
  EXPECT_EQ(count_ignored(), 2);
}

// Integrator tryout: an arrow held through a lost link drove off at 0.2 m/s as the link came back, with no
// new press. A drive input held while it is ignored drives only once let go and pressed again.
TEST(ManualOverride, AnArrowHeldThroughALostLinkDrivesOnlyOncePressedAgain) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  auto hold = [&](double seconds, double v_mps) {
    for (int i = 0; i < int(seconds * 100); ++i) {  // the lease renewed every step, as a window does
      rig.engine.set_manual(v_mps, 0.0, t);
      rig.step_to(t += 10000);
    }
  };
  auto said = [&](const std::string& text) {
    int n = 0;
    for (const auto& e : rig.engine.snapshot().events)
      n += e.text.find(text) != std::string::npos;
    return n;
  };
  hold(0.5, 0.2);
  ASSERT_DOUBLE_EQ(rig.engine.snapshot().cmd_v_mps, 0.2) << "a held arrow drives";
  rig.robot.board().set_line_cut(true);
  hold(2.0, 0.2);
  ASSERT_NE(rig.engine.snapshot().link, hal::LinkState::kUp);
  EXPECT_EQ(said("manual driving ignored: the motor board link is down"), 1);
  EXPECT_EQ(said("manual driving ignored: the motor board link is down ("), 0)
      << "the link lost was just said: not again in brackets";
  rig.robot.board().set_line_cut(false);
  hold(2.0, 0.2);  // still held as the link comes back
  ASSERT_EQ(rig.engine.snapshot().link, hal::LinkState::kUp);
  EXPECT_EQ(rig.engine.snapshot().cmd_v_mps, 0.0) << "the held arrow drove off when the link came back";
  const double y_held_m = rig.pose().y_m;
  hold(0.5, 0.2);
  EXPECT_NEAR(rig.pose().y_m, y_held_m, 1e-3) << "nothing moves while it stays held";
  // Held, but renewed more rarely than the lease lasts (a gamepad held still, a window redrawing at 4 Hz or
  // stalling): a request gone stale between renewals is not a release (review: it freed the latch).
  for (int renewal = 0; renewal < 5; ++renewal) {
    rig.engine.set_manual(0.2, 0.0, t);
    for (int i = 0; i < 70; ++i)  // 0.7 s, beyond the 0.5 s lease
      rig.step_to(t += 10000);
  }
  EXPECT_NEAR(rig.pose().y_m, y_held_m, 1e-3) << "a stale request freed the latch";
  EXPECT_EQ(
      said("manual driving: what was held while it was ignored does not drive; let go of every drive input "
           "and press again"),
      1);
  rig.engine.set_manual(0.0, 0.0, t);  // let go
  rig.step_to(t += 10000);
  hold(0.5, 0.2);  // and pressed again
  EXPECT_DOUBLE_EQ(rig.engine.snapshot().cmd_v_mps, 0.2);
  // Held through the cut again, let go and Start in the same instant (no command between): no latch is left
  // to swallow a later takeover (review)
  rig.robot.board().set_line_cut(true);
  hold(2.0, 0.2);
  rig.robot.board().set_line_cut(false);
  hold(1.0, 0.2);
  ASSERT_EQ(rig.engine.snapshot().cmd_v_mps, 0.0);
  rig.engine.set_manual(0.0, 0.0, t);
  std::string reason;
  rig.engine.start_auto(reason);  // started or refused, either way the release counted
  for (int i = 0; i < 20; ++i)
    rig.step_to(t += 10000);
  hold(0.5, 0.2);
  EXPECT_DOUBLE_EQ(rig.engine.snapshot().cmd_v_mps, 0.2) << "a fresh press takes over and drives";
}

// Operator tryout: gains Kc 255, Ki 0 made the speed loop rock the robot on the spot for 25 s while the
// console said "auto, tracking". The wheels are watched against their commands: autonomous driving stops,
// saying why.
// The rig settled, the board's gains set, half a second, and autonomous driving started; the time after.
std::uint64_t started_with_gains(test::SimulatedRig& rig, std::uint8_t kc, std::uint8_t ki) {
  std::uint64_t t = rig.settle();
  EXPECT_TRUE(rig.open_error.empty()) << rig.open_error;
  rig.engine.set_gains(kc, ki);
  for (int i = 0; i < 50; ++i)
    rig.step_to(t += 10000);
  std::string reason;
  EXPECT_TRUE(rig.engine.start_auto(reason)) << reason;
  return t;
}

TEST(WheelMonitor, GainsThatMakeTheWheelsOscillateStopAutonomousDrivingSayingWhy) {
  test::SimulatedRig rig;
  std::uint64_t t = started_with_gains(rig, 255, 0);
  ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
  std::string reason;
  const std::uint64_t started_us = t;
  while (rig.engine.snapshot().mode == control::Mode::kAuto && t < started_us + 20000000)
    rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kManual) << "still 'tracking' after 20 s";
  EXPECT_LT((t - started_us) * 1e-6, 6.0) << "stopped within a few seconds of the 3 s hold";
  EXPECT_NE(rig.engine.snapshot().reason.find("the wheels do not follow their commands"), std::string::npos)
      << rig.engine.snapshot().reason;
  EXPECT_LT(rig.pose().y_m, 0.2) << "it never got going";
  // With aumer's gains again the robot tracks, and the monitor says nothing over 10 s.
  rig.engine.set_gains(8, 5);
  for (int i = 0; i < 200; ++i)
    rig.step_to(t += 10000);
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  const double y0_m = rig.pose().y_m;
  for (int i = 0; i < 1000; ++i)
    rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto) << rig.engine.snapshot().reason;
  EXPECT_GT(rig.pose().y_m - y0_m, 2.0);
}

int wheel_reports(const app::Engine& engine) {
  int n = 0;
  for (const auto& e : engine.snapshot().events)
    n += e.text.find("do not follow") != std::string::npos;
  return n;
}

// The gains most at risk of a false report: the thesis' (Kc 2, Ki 1), the slowest speed loop. Autonomous
// driving, then by hand: forward, a slow reverse after it, turns on the spot both ways, full speed, a crawl
// back (review: a reverse after full speed reached 33–37 % of its command as the hold ended).
TEST(WheelMonitor, TheThesisGainsNeverReportDrivingThatFollowsSlowly) {
  test::SimulatedRig rig;
  std::uint64_t t = started_with_gains(rig, 2, 1);
  ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
  for (int i = 0; i < 2000; ++i)
    rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto) << rig.engine.snapshot().reason;
  rig.engine.stop_auto();
  const double holds[][3] = {{0.2, 0, 5}, {-0.2, 0, 5}, {0, 3, 4}, {0, -3, 4}, {1, 0, 3}, {-0.05, 0, 8}};
  for (const auto& [v_mps, omega_radps, for_s] : holds)
    for (int i = 0; i < int(for_s * 100); ++i) {
      rig.engine.set_manual(v_mps, omega_radps, t);
      rig.step_to(t += 10000);
    }
  EXPECT_EQ(wheel_reports(rig.engine), 0);
}

// Review: with the battery empty the board disables its drivers and refuses every speed; the operator heard
// "the wheels do not follow" after 3 s. The cause is named instead, and the wheels are not judged.
TEST(WheelMonitor, AnEmptyBatteryIsNamedNotBlamedOnTheWheels) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  rig.robot.world().battery().set_state_of_charge(0.0);
  for (int i = 0; i < 600; ++i) {  // 6 s holding an arrow
    rig.engine.set_manual(0.2, 0.0, t);
    rig.step_to(t += 10000);
  }
  EXPECT_EQ(rig.engine.snapshot().power.state, 'E');
  EXPECT_EQ(wheel_reports(rig.engine), 0);
  bool named = false;
  for (const auto& e : rig.engine.snapshot().events)
    named |= e.text == "manual driving ignored: the battery is empty (the board has disabled its drivers)";
  EXPECT_TRUE(named);
  // The empty battery is an event of its own, once; the board's refusals of the speeds (<NS5>) are then
  // expected, not a warning every 5 s for as long as it stays empty (review).
  int empties = 0, refusals = 0;
  for (const auto& e : rig.engine.snapshot().events) {
    empties += e.text.rfind("battery empty (", 0) == 0;
    refusals += e.text.find("motor board refused") != std::string::npos;
  }
  EXPECT_EQ(empties, 1);
  EXPECT_EQ(refusals, 0);
}

// Issue 16 on the unified loop: from 0.15 m and 5° off the line, every thesis tension (L = 1.2 m) settles,
// judged by the true heading and lateral RMS after the first 3 m of a 10 m run.
struct TrackingRun {
  double heading_rms_deg, lateral_rms_m;
};
TrackingRun track(double tension_m, double camera_rate_hz, double latency_s) {
  app::AumerConfig config;
  config.camera_source.rate_hz = camera_rate_hz;
  config.camera_source.latency_s = latency_s;
  config.control.tension_m = tension_m;
  app::SimSetup setup = app::SimSetup::from(config);
  setup.start = {0.15, 0.0, 5.0 * M_PI / 180};
  test::SimulatedRig rig(config, setup);
  std::uint64_t t = rig.settle();
  std::string reason;
  EXPECT_TRUE(rig.engine.start_auto(reason)) << reason;
  double heading_sq = 0, lateral_sq = 0;
  int samples = 0;
  while (rig.pose().y_m < 10.0 && t < 120000000) {
    rig.step_to(t += 10000);
    if (rig.pose().y_m < 3.0) continue;
    heading_sq += std::pow(rig.pose().heading_rad * 180 / M_PI, 2);
    lateral_sq += std::pow(rig.pose().x_m, 2);
    ++samples;
  }
  EXPECT_GT(samples, 1000) << "it drove the 7 m after the first 3";
  return {std::sqrt(heading_sq / std::max(samples, 1)), std::sqrt(lateral_sq / std::max(samples, 1))};
}

TEST(Tracking, EveryThesisTensionSettlesAt30Hz) {
  for (const double s : {1.524, 1.905, 2.286}) {
    const TrackingRun run = track(s, 30.0, 0.033);
    std::printf("30 Hz, s = %.3f m: heading RMS %.3f deg, lateral RMS %.1f mm\n", s, run.heading_rms_deg,
                run.lateral_rms_m * 1e3);
    EXPECT_LE(run.heading_rms_deg, 0.5) << "s = " << s;
    EXPECT_LE(run.lateral_rms_m, 0.010) << "s = " << s;
  }
}

TEST(Tracking, EveryThesisTensionSettlesAtTheThesisCamera) {
  for (const double s : {1.524, 1.905, 2.286}) {
    const TrackingRun run = track(s, 2.0, 0.5);
    std::printf("2 Hz, 0.5 s, s = %.3f m: heading RMS %.3f deg, lateral RMS %.1f mm\n", s,
                run.heading_rms_deg, run.lateral_rms_m * 1e3);
    EXPECT_LE(run.heading_rms_deg, 1.0) << "s = " << s;
    EXPECT_LE(run.lateral_rms_m, 0.020) << "s = " << s;
  }
}

// GIVEN autonomous driving stopped by itself (the camera unplugged: "features lost, stopped") WHEN the
// operator holds an arrow THEN the robot drives at once, with no Stop needed first.
TEST(ManualOverride, AfterAnAutonomousStopTheArrowsDriveAtOnce) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  rig.robot.camera().set_unplugged(true);
  for (int i = 0; i < 400 && rig.engine.snapshot().auto_state != control::AutoState::kStopped; ++i)
    rig.step_to(t += 10000);
  ASSERT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kStopped);
  ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
  rig.engine.set_manual(0.2, 0.0, t);
  rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kManual);
  EXPECT_DOUBLE_EQ(rig.engine.snapshot().cmd_v_mps, 0.2);
}

std::map<std::string, std::pair<std::string, std::string>> commands_by_time(const fs::path& csv,
                                                                            double time_offset_s) {
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  std::vector<std::string> names;
  std::stringstream h(header);
  for (std::string name; std::getline(h, name, ',');)
    names.push_back(name);
  const auto column = [&](const std::string& name) {
    return std::find(names.begin(), names.end(), name) - names.begin();
  };
  const auto t_col = column("t_s"), v_col = column("cmd_v_mps"), w_col = column("cmd_omega_radps");
  std::map<std::string, std::pair<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream l(line);
    for (std::string cell; std::getline(l, cell, ',');)
      cells.push_back(cell);
    char t[32];
    std::snprintf(t, sizeof t, "%.3f", std::stod(cells[t_col]) + time_offset_s);
    rows[t] = {cells[v_col], cells[w_col]};
  }
  return rows;
}

// `aumer sim` and `aumer console --headless --clock sim --auto`, from the same start with the same seed and
// camera: the same Engine::step makes the same wheel command at every logged instant.
TEST(OneEngine, AumerSimAndTheHeadlessConsoleCommandTheSameWheels) {
  const fs::path dir = fs::path(testing::TempDir()) / "one_engine";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string aumer = AUMER_BINARY;
  ASSERT_EQ(std::system((aumer + " sim --config " AUMER_SOURCE_DIR "/assets/config/aumer.yaml --out " +
                         (dir / "sim").string() +
                         " --distance 2.5 --camera-rate 30 --latency 0.033 --seed 1 >/dev/null 2>&1")
                            .c_str()),
            0);
  ASSERT_EQ(std::system((aumer +
                         " console --config " AUMER_SOURCE_DIR
                         "/assets/config/aumer.yaml --headless --clock sim --auto --duration 12 --log " +
                         (dir / "console").string() + " >/dev/null 2>&1")
                            .c_str()),
            0);
  // The sim's times are the clock's (it starts at 1 ms); the console's start at its first step.
  auto sim = commands_by_time(dir / "sim" / "trajectory.csv", -0.001);
  const auto console = commands_by_time(dir / "console" / "session.csv", 0.0);
  // The sim's last row is its end (the engine's shutdown stops the wheels there), where the console drives
  // on.
  ASSERT_FALSE(sim.empty());
  const auto last = std::max_element(sim.begin(), sim.end(), [](const auto& a, const auto& b) {
    return std::stod(a.first) < std::stod(b.first);
  });
  EXPECT_EQ(last->second, (std::pair<std::string, std::string>{"0.0000", "0.00000"}));
  sim.erase(last);
  int compared = 0, moving = 0;
  for (const auto& [t, command] : sim) {
    const auto it = console.find(t);
    if (it == console.end()) continue;
    ++compared;
    moving += std::stod(command.first) > 0.2;
    EXPECT_EQ(it->second, command) << "at t = " << t << " s";
  }
  EXPECT_GT(compared, 150) << "the runs overlap for the whole drive";
  EXPECT_GT(moving, 120) << "autonomous driving at cruise speed";
}

// The engine driving autonomously (4 s and `extra_steps` × 10 ms), then its camera rolled by
// `roll_deg_at(seconds since)` beyond the configured mount for 10 s. What the engine did meanwhile.
struct RollWatch {
  std::string said;                   // the first "vision: no pose taken: …" event
  double said_s = -1;                 // its time since the roll began
  double last_taken_s = -1;           // the last frame taken as a pose, since the roll began
  double roll_at_last_taken_deg = 0;  // the camera's roll then
  double worst_lateral_m = 0;
  control::Mode mode = control::Mode::kAuto;
  std::string reason;
  std::optional<vision::PoseEstimate> estimate;
};
RollWatch watch_a_roll(int extra_steps, const std::function<double(double)>& roll_deg_at) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  RollWatch w;
  EXPECT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  EXPECT_TRUE(rig.engine.start_auto(reason)) << reason;
  for (int i = 0; i < 400 + extra_steps; ++i)  // driving, the roll checked all along
    rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking);
  const std::uint64_t began_us = t;
  const vision::CameraMount configured = rig.robot.world().settings().mount;
  std::uint64_t last_taken_us = rig.engine.snapshot().last_taken_capture_us;
  for (int i = 0; i < 1000; ++i) {
    vision::CameraMount rolled = configured;
    rolled.roll_rad += roll_deg_at((t - began_us) * 1e-6) * M_PI / 180.0;
    rig.robot.world().set_mount(rolled);
    rig.step_to(t += 10000);
    for (const auto& e : rig.engine.snapshot().events)
      if (w.said.empty() && e.text.rfind("vision: no pose taken: the cross tees", 0) == 0) {
        w.said = e.text;
        w.said_s = (double(e.t_us) - double(began_us)) * 1e-6;
      }
    rig.engine.clear_events();
    const auto& s = rig.engine.snapshot();
    if (s.last_taken_capture_us > last_taken_us) {
      last_taken_us = s.last_taken_capture_us;
      w.last_taken_s = (double(last_taken_us) - double(began_us)) * 1e-6;
      w.roll_at_last_taken_deg = roll_deg_at(w.last_taken_s);
    }
    w.worst_lateral_m = std::max(w.worst_lateral_m, std::abs(rig.pose().x_m));
  }
  const auto& s = rig.engine.snapshot();
  w.mode = s.mode;
  w.reason = s.reason;
  w.estimate = s.estimate;
  std::printf(
      "roll watch (+%d ms): named %.2f s after; last pose %.2f s after, at %.2f°; worst lateral %.3f m\n",
      10 * extra_steps, w.said_s, w.last_taken_s, w.roll_at_last_taken_deg, w.worst_lateral_m);
  return w;
}

// GIVEN autonomous driving with the mount as configured WHEN the camera's bracket is knocked 3° about its
// optical axis THEN the engine's once-a-second roll check sees it within a little over a second, whenever in
// that second the knock comes, takes no pose from then on (a 3° roll the pose does not know is about 1.4° of
// heading and 100 mm of lateral position off), says why, and the navigator stops for want of a pose, then
// gives up.
TEST(RollCheck, ABracketKnockedOnTheWayStopsThePosesSayingWhy) {
  for (int extra_steps : {0, 25, 50, 75}) {
    const RollWatch w = watch_a_roll(extra_steps, [](double) { return 3.0; });
    ASSERT_FALSE(w.said.empty()) << "no event named the roll";
    std::printf("%s\n", w.said.c_str());
    EXPECT_NE(w.said.find("median +"), std::string::npos) << w.said;
    EXPECT_NE(w.said.find("set mount.roll_deg to about"), std::string::npos) << w.said;
    // Checked once a second, then on every frame until three places of five, 5 cm apart (0.2 s at the
    // 0.23 m/s cruise), or three frames of one place, read beyond 1°: 0.34–1.12 s measured.
    EXPECT_LT(w.said_s, 2.0) << w.said;
    EXPECT_LT(w.last_taken_s, w.said_s) << "a pose was taken after the roll was named";
    ASSERT_TRUE(w.estimate);
    EXPECT_FALSE(w.estimate->ok);
    EXPECT_NE(w.estimate->error.find("cross tees"), std::string::npos) << w.estimate->error;
    // Stopped for want of a pose, then (5 s on) autonomous driving ended.
    EXPECT_EQ(w.mode, control::Mode::kManual) << w.reason;
    EXPECT_NE(w.reason.find("ceiling features lost: stopped"), std::string::npos) << w.reason;
    EXPECT_LT(w.worst_lateral_m, 0.06) << "steered by poses from the knocked camera";
  }
}

// GIVEN autonomous driving WHEN the bracket slowly turns, 0.25° a second (no jump for the filter's gate to
// refuse) THEN no pose is taken once the roll is past the 1° limit, the frames say why, and the navigator
// stops for want of a pose; the median names the roll, and not before the roll is near the limit.
TEST(RollCheck, ABracketTurningSlowlyIsCaughtAtTheLimit) {
  const RollWatch w = watch_a_roll(0, [](double s) { return 0.25 * s; });
  EXPECT_LT(w.roll_at_last_taken_deg, 1.0) << "a pose taken at a roll of " << w.roll_at_last_taken_deg << "°";
  ASSERT_FALSE(w.said.empty()) << "no event named the roll";
  // The filter's gate refused the poses after 0.68° (their heading drifts from the odometry's); the median
  // named the roll at 1.12°.
  EXPECT_GT(w.said_s, 3.2) << "named before the roll reached 0.8°: " << w.said;
  ASSERT_TRUE(w.estimate);
  EXPECT_FALSE(w.estimate->ok);
  EXPECT_NE(w.estimate->error.find("cross tees"), std::string::npos) << w.estimate->error;
  EXPECT_NE(w.reason.find("ceiling features lost"), std::string::npos) << w.reason;
}

// A camera that reports every `period`th frame unreadable, as the file camera does ("unreadable image
// (skipped)", cleared by its next good frame).
class SkippingCamera final : public hal::Camera {
 public:
  SkippingCamera(hal::Camera& inner, int period) : inner_(inner), period_(period) {}
  bool open(std::string& error) override { return inner_.open(error); }
  void close() override { inner_.close(); }
  std::optional<hal::CameraFrame> grab(std::uint64_t now_us) override {
    auto frame = inner_.grab(now_us);
    if (!frame) return frame;
    if (skipping && ++count_ % period_ == 0) {
      fault_ = "camera file:x.png: unreadable image (skipped)";
      return std::nullopt;
    }
    fault_.clear();
    return frame;
  }
  std::string describe() const override { return "skipping"; }
  std::string fault() const override { return fault_; }
  bool skipping = false;

 private:
  hal::Camera& inner_;
  int period_;
  int count_ = 0;
  std::string fault_;
};

// GIVEN autonomous driving WHEN every third frame is unreadable (a recording's damaged frames) THEN the
// others give poses and the robot keeps tracking: a frame skipped is no camera outage, whose return holds
// the poses for a median of the roll (review: 2 of 120 frames gave a pose, "camera back, checking its roll",
// and the robot stopped).
TEST(RollCheck, FramesSkippedNowAndThenAreNoOutage) {
  app::AumerConfig config;
  app::SimSetup setup = app::SimSetup::from(config);
  app::LockstepRobot robot(config, setup);
  SkippingCamera camera(robot.camera(), 3);
  app::Engine engine(config, robot.board(), camera);
  std::string error;
  std::uint64_t t = 1000;
  ASSERT_TRUE(engine.open(t, error)) << error;
  for (t += 10000; t < 1500000; t += 10000) {
    robot.advance_to(t);
    engine.step(t);
  }
  ASSERT_TRUE(engine.snapshot().pose_known);
  std::string reason;
  ASSERT_TRUE(engine.start_auto(reason)) << reason;
  for (int i = 0; i < 200; ++i) {
    robot.advance_to(t += 10000);
    engine.step(t);
  }
  ASSERT_EQ(engine.snapshot().auto_state, control::AutoState::kTracking);
  const std::uint64_t taken_before = engine.snapshot().frames_taken;
  camera.skipping = true;
  bool said_checking = false;
  for (int i = 0; i < 400; ++i) {
    robot.advance_to(t += 10000);
    engine.step(t);
    said_checking |= engine.snapshot().reason.find("checking its roll") != std::string::npos;
  }
  const auto& s = engine.snapshot();
  EXPECT_GT(s.frames_taken - taken_before, 60u) << "two frames of three are good: 80 in 4 s at 30 Hz";
  EXPECT_EQ(s.auto_state, control::AutoState::kTracking) << s.reason;
  EXPECT_FALSE(said_checking);
}

// GIVEN autonomous driving WHEN the camera is unplugged for a second and comes back knocked 3° on its bracket
// or as it was THEN no pose is taken from its first frame alone: the returned camera's roll is judged on a
// median, as at the start (one frame's reading may pass a roll a little over the limit, and the filter's gate
// is wide after a second of odometry alone); the knocked one is named and never steers, and the one as it was
// resumes tracking, the navigator naming the wait as the camera's. (The camera reports no fault from the step
// it is back, a latency before its first frame: the check was not reset at all before.)
TEST(RollCheck, ACameraPluggedBackIsJudgedOnAMedianBeforeItsPoses) {
  for (const double rolled_deg : {3.0, 0.0}) {
    test::SimulatedRig rig;
    std::uint64_t t = drive_autonomously(rig, 400);
    ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
    ASSERT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking);
    rig.robot.camera().set_unplugged(true);
    for (int i = 0; i < 100; ++i)
      rig.step_to(t += 10000);
    vision::CameraMount mount = rig.robot.world().settings().mount;
    mount.roll_rad += rolled_deg * M_PI / 180.0;
    rig.robot.world().set_mount(mount);
    rig.robot.camera().set_unplugged(false);
    const std::uint64_t plugged_us = t;
    rig.engine.clear_events();
    std::string said_roll;
    std::vector<std::string> reasons_until_pose{rig.engine.snapshot().reason};
    bool said_back = false;
    std::uint64_t first_frame_us = 0, first_taken_us = 0;
    double worst_lateral_m = 0;
    for (int i = 0; i < 300; ++i) {
      rig.step_to(t += 10000);
      const auto& s = rig.engine.snapshot();
      if (!first_frame_us && s.frame_capture_us > plugged_us) first_frame_us = s.frame_capture_us;
      if (first_frame_us && !first_taken_us && s.reason != reasons_until_pose.back())
        reasons_until_pose.push_back(s.reason);
      if (!first_taken_us && s.last_taken_capture_us > plugged_us) first_taken_us = s.last_taken_capture_us;
      for (const auto& e : s.events) {
        if (said_roll.empty() && e.text.rfind("vision: no pose taken: the cross tees", 0) == 0)
          said_roll = e.text;
        said_back |= e.text == "autonomous: camera back: tracking";
      }
      rig.engine.clear_events();
      if (first_frame_us) worst_lateral_m = std::max(worst_lateral_m, std::abs(rig.pose().x_m));
    }
    ASSERT_NE(first_frame_us, 0u) << "no frame after the camera came back";
    std::printf("camera back rolled %+.1f°: first frame %.3f s after, first pose %.3f s after; %s\n",
                rolled_deg, (first_frame_us - plugged_us) * 1e-6,
                first_taken_us ? (first_taken_us - plugged_us) * 1e-6 : -1.0,
                said_roll.empty() ? "(no roll named)" : said_roll.c_str());
    EXPECT_NE(first_taken_us, first_frame_us) << "the first frame back was taken alone";
    if (rolled_deg != 0.0) {
      EXPECT_EQ(first_taken_us, 0u) << "a pose was taken from the knocked camera";
      EXPECT_NE(said_roll.find("here (3 frames)"), std::string::npos) << said_roll;
      EXPECT_LT(worst_lateral_m, 0.06) << "steered by poses from the knocked camera";
    } else {
      EXPECT_NE(first_taken_us, 0u) << "the camera as it was gave no pose";
      EXPECT_TRUE(said_roll.empty()) << said_roll;
      EXPECT_EQ(reasons_until_pose,
                (std::vector<std::string>{"camera down: slowing", "camera back, checking its roll: slowing",
                                          ""}))  // then tracking
          << "the wait for a median is the camera's, not 'ceiling features lost'";
      EXPECT_TRUE(said_back) << "the wait is the camera's, and so is the return";
      EXPECT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking);
    }
  }
}

// GIVEN a robot driving 1 m on its encoders while every frame is refused WHEN the chapter-7 J are asked THEN
// the odometry-only schemes have one (by hand: 0.1 m off the whole metre, 0.1 m²) and the schemes that use
// vision and the filter have none, not 0; and over no distance nothing has one (a CLI audit: J 0.0 for all
// six schemes of a run that never moved).
TEST(FusionRecorder, AJIsOnlyOverDataItHad) {
  const odometry::OdometryGeometry geometry;
  app::FusionRecorder recorder(geometry, vision::VehiclePose{0.0, 0.0, 0.0}, 0.0);
  app::FusionRecorder still(geometry, vision::VehiclePose{0.0, 0.0, 0.0}, 0.0);
  app::EngineSnapshot s;
  s.telemetry = hal::MotorTelemetry{};
  vision::PoseEstimate refused;
  refused.error = "refused";
  s.estimate = refused;
  for (int k = 0; k <= 100; ++k) {
    s.telemetry->stamp_us = 1000 + 10000 * std::uint64_t(k);
    s.frame_sequence = std::uint64_t(k);
    recorder.observe(s, vision::VehiclePose{0.1, 0.01 * k, 0.0});  // the true pose drifts 0.1 m off
    still.observe(s, vision::VehiclePose{0.1, 0.0, 0.0});
  }
  ASSERT_EQ(recorder.vision_poses(), 0u);
  for (std::size_t i = 0; i < recorder.schemes().size(); ++i) {
    const auto& scheme = recorder.schemes()[i];
    if (scheme.vision_use() == odometry::VisionUse::kNone) {
      ASSERT_TRUE(recorder.scheme_J_m2(i)) << scheme.name();
      EXPECT_NEAR(*recorder.scheme_J_m2(i), 0.1, 1e-9) << scheme.name();
      EXPECT_TRUE(recorder.at_capture_J_m2(i)) << scheme.name();
    } else {
      EXPECT_FALSE(recorder.scheme_J_m2(i)) << scheme.name();
      EXPECT_FALSE(recorder.at_capture_J_m2(i)) << scheme.name();
      EXPECT_FALSE(recorder.thesis_scheme_J_m2(i)) << scheme.name();
    }
    EXPECT_FALSE(still.scheme_J_m2(i)) << scheme.name() << " over no distance";
  }
  EXPECT_FALSE(recorder.filter_J_m2());
  ASSERT_TRUE(recorder.tracking_J_m2());
  EXPECT_NEAR(*recorder.tracking_J_m2(), 0.1, 1e-9);
  EXPECT_FALSE(still.tracking_J_m2());
}

// The operator lets go and presses Stop at `t`: the simulated time until the board's references are zero,
// stepping on from `t` (none when they are not zero within 3 s).
std::optional<std::uint64_t> us_until_a_stop_reaches_the_board(test::SimulatedRig& rig, std::uint64_t t) {
  rig.engine.set_manual(0.0, 0.0, t, true);
  rig.engine.stop_auto("stopped by the operator");
  for (const std::uint64_t stopped_us = t; t < stopped_us + 3000000; t += 10000) {
    rig.step_to(t);
    const firmware::Board& board = rig.robot.board().board();
    if (board.reference_mradps(0) == 0 && board.reference_mradps(1) == 0) return t - stopped_us;
  }
  return std::nullopt;
}

// A gamepad's stick never quite still, moving the manual command every 10 ms engine step for `steps` steps
// from `t`, `each_step(step)` called before each step is taken; the time after the last.
template <typename EachStep>
std::uint64_t drive_a_wobbling_stick(test::SimulatedRig& rig, std::uint64_t t, int steps,
                                     EachStep each_step) {
  for (int step = 0; step < steps; ++step, t += 10000) {
    const double wobble = 0.02 * ((step % 7) - 3);
    rig.engine.set_manual(0.15 + wobble, 0.3 * wobble, t, false);
    each_step(step);
    rig.step_to(t);
  }
  return t;
}

}  // namespace

// Review: a gamepad's stick changes the manual command every engine step, so the engine sent an <S> every
// step, 100 a second: 1400 bytes on a 9600-baud line that carries 960. The surplus queued (in the kernel;
// here in the simulated line's own queue) and a Stop reached the board seconds late. The host now sends no
// faster than the line carries, the newest command waiting for room: here, 10 s of a stick moving every step,
// then a Stop, on the simulated clock.
TEST(ManualOverride, AStickMovingEveryStepNeverQueuesCommandsBehindAStop) {
  aumer::test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  t = drive_a_wobbling_stick(rig, t, 1000, [](int) {});
  ASSERT_GT(std::abs(rig.robot.board().board().reference_mradps(0)), 500) << "it was driving";
  const std::optional<std::uint64_t> delay_us = us_until_a_stop_reaches_the_board(rig, t);
  ASSERT_TRUE(delay_us) << "the Stop never reached the board";
  EXPECT_LE(*delay_us, 50000u) << "the Stop behind queued commands";
}

// GIVEN a stick moving every step, whose speed commands fill the 9600-baud line (as in the test above) WHEN
// the operator sets the gains twenty times meanwhile THEN a Stop reaches the board as fast as without them:
// the line's pacing counts every frame it carries, not only the <S> frames (stop 38's list: each other frame
// added its bytes to a queue the <S> frames kept full).
TEST(ManualOverride, OtherFramesOnAFullLineQueueNoCommandsBehindAStop) {
  aumer::test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  t = drive_a_wobbling_stick(rig, t, 500, [&](int step) {
    if (step >= 200 && step < 220) rig.engine.set_gains(8, static_cast<std::uint8_t>(5 + step % 2));
  });
  ASSERT_GT(std::abs(rig.robot.board().board().reference_mradps(0)), 500) << "it was driving";
  const std::optional<std::uint64_t> delay_us = us_until_a_stop_reaches_the_board(rig, t);
  ASSERT_TRUE(delay_us) << "the Stop never reached the board";
  EXPECT_LE(*delay_us, 50000u) << "the Stop behind queued commands";
}

// The events since the last call, as one text per line (and forgotten by the engine).
std::string take_events(app::Engine& engine) {
  std::string text;
  for (const auto& e : engine.snapshot().events)
    text += e.text + "\n";
  engine.clear_events();
  return text;
}

// GIVEN a robot standing with a pose WHEN it is lifted and set down 0.3 m aside and turned 10° (its wheels
// never turn) THEN Start is refused while the filter gates its frames, saying so, and within about a second
// the pose is found again from frames that agree with each other, with an event. Before, every frame after
// was gated and the pose stayed the odometry's, 0.3 m and 10° off with σ 1 mm, and Start drove on it.
TEST(Relocalisation, ARobotLiftedAndSetDownElsewhereIsFoundAgainSayingSo) {
  test::SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  vision::VehiclePose moved = rig.pose();
  moved.x_m += 0.3;
  moved.heading_rad += 10 * M_PI / 180;
  rig.robot.world().set_pose(moved);
  const std::uint64_t moved_us = t;
  for (int i = 0; i < 30; ++i)
    rig.step_to(t += 10000);
  std::string reason;
  EXPECT_FALSE(rig.engine.start_auto(reason));
  EXPECT_NE(
      reason.find("no fresh pose: the filter gates the camera's last frames (last frame: it disagrees with "
                  "the odometry by +0.3"),
      std::string::npos)
      << reason;
  std::string events = take_events(rig.engine);
  for (; t < moved_us + 3000000 && events.find("pose found again") == std::string::npos; t += 10000) {
    rig.step_to(t);
    events += take_events(rig.engine);
  }
  ASSERT_NE(events.find("vision: pose found again +0.300 m aside and +10.0° round from the odometry's"),
            std::string::npos)
      << events;
  EXPECT_LE(t - moved_us, 2500000u) << "two seconds of frames that agree, and their latency";
  const auto& s = rig.engine.snapshot();
  EXPECT_EQ(s.relocalisations, 1u);
  EXPECT_NEAR(s.pose.x_m, moved.x_m, 0.01);
  EXPECT_NEAR(s.pose.heading_rad, moved.heading_rad, 0.3 * M_PI / 180);
  for (int i = 0; i < 10; ++i)
    rig.step_to(t += 10000);
  EXPECT_TRUE(rig.engine.start_auto(reason)) << reason;
}

// GIVEN autonomous driving WHEN the robot is pushed 0.15 m aside THEN it slows, naming the dispute, takes the
// pose the frames agree on, tracks again from it, and is back on the line; without the restart it steered
// on the odometry's pose, 0.15 m off, for the rest of the run.
TEST(Relocalisation, APushWhileDrivingSlowsThenTracksFromTheFoundPose) {
  test::SimulatedRig rig;
  std::uint64_t t = drive_autonomously(rig, 300);
  ASSERT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking);
  take_events(rig.engine);
  vision::VehiclePose pushed = rig.pose();
  pushed.x_m += 0.15;
  rig.robot.world().set_pose(pushed);
  const std::uint64_t pushed_us = t;
  std::string events;
  std::uint64_t slowed_us = 0;
  for (int i = 0; i < 400; ++i) {
    rig.step_to(t += 10000);
    const std::string now = take_events(rig.engine);
    if (!slowed_us && now.find("disagree with the odometry: slowing") != std::string::npos) slowed_us = t;
    events += now;
  }
  // Two frames that agree with each other and not with the filter slow it at once (review: it drove on at
  // cruise speed until the half-second grace ran out).
  EXPECT_LE(slowed_us - pushed_us, 200000u) << events;
  const size_t slowing = events.find("autonomous: the camera's frames disagree with the odometry: slowing");
  const size_t found = events.find("vision: pose found again +0.15");
  const size_t tracking = events.find("autonomous: camera and odometry agree again: tracking");
  ASSERT_NE(slowing, std::string::npos) << events;
  ASSERT_NE(found, std::string::npos) << events;
  ASSERT_NE(tracking, std::string::npos) << events;
  EXPECT_LT(slowing, found) << events;
  EXPECT_LT(found, tracking) << events;
  for (int i = 0; i < 1500; ++i)
    rig.step_to(t += 10000);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
  EXPECT_NEAR(rig.pose().x_m, 0.0, 0.03) << "back on the line";
  EXPECT_NEAR(rig.engine.snapshot().pose.x_m, rig.pose().x_m, 0.01);
}

// GIVEN a camera whose frames arrive 7 s after their capture, more than the filter keeps THEN the engine says
// so once and takes no pose from them (before, `aumer sim --latency 3.05` dropped every frame unsaid, the
// frames counted as taken).
TEST(Relocalisation, FramesOlderThanTheFiltersHistoryAreSaidAndNotTaken) {
  app::AumerConfig config;
  app::SimSetup setup = app::SimSetup::from(config);
  setup.camera.latency_s = 7.0;
  test::SimulatedRig rig(config, setup);
  std::uint64_t t = 1000;
  ASSERT_TRUE(rig.engine.open(t, rig.open_error)) << rig.open_error;
  std::string events;
  for (int i = 0; i < 1200; ++i) {
    rig.step_to(t += 10000);
    events += take_events(rig.engine);
  }
  const std::string said = "older than the filter's 6 s of history: its pose is not used";
  const size_t first = events.find(said);
  ASSERT_NE(first, std::string::npos) << events;
  EXPECT_EQ(events.find(said, first + 1), std::string::npos) << "said once\n" << events;
  const auto& s = rig.engine.snapshot();
  EXPECT_GT(s.frames_ok, s.frames_taken);
  // No fresh pose, and said as its own cause: too old is no dispute with the odometry (review: it read as
  // one), nor "no camera frame has given one", as every frame gave one.
  std::string reason;
  EXPECT_FALSE(rig.engine.start_auto(reason));
  EXPECT_EQ(reason.find("disagree"), std::string::npos) << reason;
  EXPECT_EQ(reason.find("gates"), std::string::npos) << reason;
  EXPECT_NE(reason.find("no fresh pose"), std::string::npos) << reason;
  EXPECT_NE(reason.find("(last frame: its pose came older than the filter's 6 s of history: the camera's "
                        "latency is too long)"),
            std::string::npos)
      << reason;
}

// GIVEN autonomous driving at the thesis' 2 Hz WHEN one frame is an outlier (the robot seen 0.2 m aside for
// that one exposure, as a wrong runner pair would give) THEN the filter gates it, and the robot neither slows
// nor relocalises: a lone gated frame still counts as fresh vision. Counted as stale, its gap (1 s with the
// next frame) would outlast the half-second grace and slow the robot for nothing (review).
TEST(Relocalisation, ALoneOutlierAt2HzNeitherSlowsNorMovesThePose) {
  app::AumerConfig config;
  config.camera_source.rate_hz = 2.0;  // as `aumer sim` sets it: the engine's grace follows the camera's
  config.camera_source.latency_s = 0.5;
  const app::SimSetup setup = app::SimSetup::from(config);
  test::SimulatedRig rig(config, setup);
  std::uint64_t t = drive_autonomously(rig, 600);
  ASSERT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking);
  take_events(rig.engine);
  const std::uint32_t gated_before = rig.engine.snapshot().filter_gated;
  const double cruise_mps = rig.engine.snapshot().cmd_v_mps;
  // Seen aside for 49 of the 50 steps of one frame period: one exposure, whatever its phase.
  vision::VehiclePose aside = rig.pose();
  aside.x_m += 0.2;
  rig.robot.world().set_pose(aside);
  for (int i = 0; i < 49; ++i)
    rig.step_to(t += 10000);
  vision::VehiclePose back = rig.pose();
  back.x_m -= 0.2;
  rig.robot.world().set_pose(back);
  std::string events;
  double slowest_mps = cruise_mps;
  for (int i = 0; i < 300; ++i) {
    rig.step_to(t += 10000);
    events += take_events(rig.engine);
    slowest_mps = std::min(slowest_mps, rig.engine.snapshot().cmd_v_mps);
    ASSERT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking)
        << i << " " << rig.engine.snapshot().reason << "\n"
        << events;
  }
  ASSERT_EQ(rig.engine.snapshot().filter_gated, gated_before + 1) << "one frame, and it was gated\n"
                                                                  << events;
  EXPECT_EQ(events.find("slowing"), std::string::npos) << events;
  EXPECT_EQ(events.find("pose found again"), std::string::npos) << events;
  EXPECT_GT(slowest_mps, 0.9 * cruise_mps);
  EXPECT_NEAR(rig.engine.snapshot().pose.x_m, rig.pose().x_m, 0.02);
}

}  // namespace aumer

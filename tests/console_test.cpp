// The console's rules, driven as an operator would but without a window: the real engine thread, the
// simulated robot (firmware on a pseudo-terminal behind the serial backend, rendered camera), the drive
// lease.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "app/console_controller.h"
#include "app/drive_lease.h"
#include "app/engine.h"
#include "app/engine_runner.h"
#include "app/robot.h"
#include "firmware/host/pty_firmware.h"

namespace aumer::app {
namespace {

using namespace std::chrono_literals;

std::uint64_t now() {
  return firmware::monotonic_us();
}

// Hand-checked: 0.2 m/s on a 0.5 m radius turns at 0.4 rad/s.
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
  lease.release_all();
  EXPECT_FALSE(lease.request(3'000'001).active) << "focus loss stops at once";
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

// The whole console stack with the simulated robot, in real time.
class ConsoleStack : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    robot_ = Robot::create(config_, error);
    ASSERT_TRUE(robot_) << error;
    engine_ = std::make_unique<Engine>(config_, *robot_->board, *robot_->camera);
    ASSERT_TRUE(engine_->open(now(), error)) << error;
    runner_ = std::make_unique<EngineRunner>(*engine_, config_.control.rate_hz);
    runner_->start();
    controller_ = std::make_unique<ConsoleController>(*runner_, config_.control);
    ASSERT_TRUE(
        wait_for([&](const EngineSnapshot& s) { return s.link == hal::LinkState::kUp && s.pose_known; }, 5s))
        << "the simulated board never answered, or no pose";
  }
  void TearDown() override {
    if (runner_) runner_->stop();
  }
  // Runs the UI's per-frame update for `duration`, with auto-repeat of `held` keys every 33 ms.
  void frames_for(std::chrono::milliseconds duration, std::initializer_list<DriveKey> held = {}) {
    const auto end = std::chrono::steady_clock::now() + duration;
    while (std::chrono::steady_clock::now() < end) {
      for (DriveKey k : held)
        controller_->key(k, true, now());
      controller_->update(now());
      std::this_thread::sleep_for(33ms);
    }
  }
  template <class Predicate>
  bool wait_for(Predicate done, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (done(runner_->snapshot())) return true;
      controller_->update(now());
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }
  AumerConfig config_;
  std::unique_ptr<Robot> robot_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<EngineRunner> runner_;
  std::unique_ptr<ConsoleController> controller_;
};

TEST_F(ConsoleStack, UpArrowDrivesForwardAndKeyUpStops) {
  controller_->key(DriveKey::kForward, true, now());
  frames_for(800ms, {DriveKey::kForward});
  // Under a sanitizer everything is slower: keep holding until the wheels answer (at most 2 s more).
  for (int i = 0;
       i < 60 && !(runner_->snapshot().telemetry && runner_->snapshot().telemetry->left_speed_mradps > 1500);
       ++i)
    frames_for(33ms, {DriveKey::kForward});
  EngineSnapshot s = runner_->snapshot();
  EXPECT_NEAR(s.cmd_v_mps, config_.control.manual_speed_mps, 1e-9);
  EXPECT_GT(s.cmd_left_mradps, 2000);  // 0.2 m/s on 88 mm wheels: 2.27 rad/s
  EXPECT_EQ(s.cmd_left_mradps, s.cmd_right_mradps);
  ASSERT_TRUE(s.telemetry);
  EXPECT_GT(s.telemetry->left_speed_mradps, 1500) << "the firmware's PI loop drives the wheels";
  EXPECT_GT(robot_->sim->pose().y_m, 0.05);
  controller_->key(DriveKey::kForward, false, now());
  controller_->update(now());
  EXPECT_TRUE(wait_for(
      [](const EngineSnapshot& x) { return x.cmd_left_mradps == 0 && x.cmd_right_mradps == 0; }, 100ms))
      << "key-up stops within one engine step";
}

TEST_F(ConsoleStack, LostKeyUpStopsWhenTheLeaseRunsOut) {
  const auto pressed = std::chrono::steady_clock::now();
  controller_->key(DriveKey::kForward, true, now());  // pressed once, then nothing: the key-up was lost
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.cmd_v_mps > 0.1; }, 400ms));
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.cmd_v_mps == 0.0; }, 1000ms));
  const double stopped_after_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - pressed).count();
  EXPECT_GT(stopped_after_s, 0.45) << "the lease holds for its 0.5 s";
}

TEST_F(ConsoleStack, FocusLossAndTextFocusStop) {
  frames_for(300ms, {DriveKey::kForward});
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1);
  controller_->focus_lost();
  controller_->update(now());
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.cmd_v_mps == 0.0; }, 100ms));
  frames_for(300ms, {DriveKey::kForward});
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1);
  controller_->text_focus(true);  // the operator clicked into the tension spinner
  frames_for(100ms, {DriveKey::kForward});
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0) << "arrows edit the field, they do not drive";
}

TEST_F(ConsoleStack, EngineStopsWhenTheUiStopsRenewing) {
  runner_->with([](Engine& e) {
    e.set_manual(0.2, 0.0, now());
    return 0;
  });
  std::this_thread::sleep_for(200ms);
  EXPECT_GT(runner_->snapshot().cmd_v_mps, 0.1);
  std::this_thread::sleep_for(500ms);  // a hung UI thread: no more updates
  EXPECT_EQ(runner_->snapshot().cmd_v_mps, 0.0);
}

TEST_F(ConsoleStack, StartTracksAndStopReturnsToManualStopped) {
  std::string reason;
  ASSERT_TRUE(controller_->start(reason)) << reason;
  EXPECT_TRUE(wait_for([&](const EngineSnapshot& x) { return x.cmd_v_mps > 0.2; }, 500ms));
  EngineSnapshot s = runner_->snapshot();
  EXPECT_EQ(s.mode, control::Mode::kAuto);
  EXPECT_EQ(s.auto_state, control::AutoState::kTracking);
  EXPECT_TRUE(s.spline_valid);
  frames_for(500ms);
  controller_->stop();
  s = runner_->snapshot();
  EXPECT_EQ(s.mode, control::Mode::kManual);
  EXPECT_EQ(s.cmd_v_mps, 0.0);
  EXPECT_EQ(s.cmd_left_mradps, 0);
}

TEST_F(ConsoleStack, LinkLostIsShownAndNothingIsCommanded) {
  std::string reason;
  ASSERT_TRUE(controller_->start(reason)) << reason;
  frames_for(300ms);
  robot_->sim->set_line_cut(true);
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.link == hal::LinkState::kSilent; }, 1500ms));
  frames_for(200ms);
  const EngineSnapshot s = runner_->snapshot();
  EXPECT_EQ(s.cmd_v_mps, 0.0);
  EXPECT_NE(s.reason.find("link"), std::string::npos) << s.reason;
  // The board's own watchdog stopped the wheels (no command reached it for longer than its watchdog).
  std::this_thread::sleep_for(600ms);
  const double y0 = robot_->sim->pose().y_m;
  std::this_thread::sleep_for(300ms);
  EXPECT_NEAR(robot_->sim->pose().y_m, y0, 0.005);
  robot_->sim->set_line_cut(false);
  EXPECT_TRUE(wait_for([](const EngineSnapshot& x) { return x.link == hal::LinkState::kUp; }, 1500ms))
      << "recovers without a restart";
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
}

}  // namespace
}  // namespace aumer::app

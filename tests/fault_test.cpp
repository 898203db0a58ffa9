// Faults, as a robot meets them: a noisy serial line (a shim on the pseudo-terminal flipping, dropping and
// duplicating bytes), the host process killed mid-drive, the camera unplugged and plugged back, the session
// log killed at a random moment, and ten simulated minutes at full rate.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <termios.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>
#include <sstream>

#include "app/engine/engine.h"
#include "app/engine/engine_runner.h"
#include "core/model/drive_train.h"
#include "firmware/host/line_speed.h"
#include "firmware/host/pty_firmware.h"
#include "hal/camera.h"
#include "hal/motor_board.h"
#include "hal/protocol_link.h"
#include "hal/sim_motor_board.h"
#include "tests/sim_rig.h"
#include "tests/support.h"
#include "tests/termios2_support.h"

namespace aumer {
namespace {

using test::now_us;
using test::TempLink;

// A serial line with faults between two file descriptors: each byte is, at the set rates, bit-flipped
// (one random bit), dropped, or sent twice.
class FaultyLine {
 public:
  FaultyLine(int host_side, int board_side, double rate, std::uint64_t seed)
      : fds_{host_side, board_side}, rate_(rate), rng_(seed) {}
  void relay() {
    for (int from = 0; from < 2; ++from) {
      char buffer[256];
      const ssize_t n = read(fds_[from], buffer, sizeof buffer);
      if (n <= 0) continue;
      std::string out;
      for (ssize_t i = 0; i < n; ++i) {
        char c = buffer[i];
        ++bytes;
        if (enabled && chance()) {
          c = static_cast<char>(c ^ (1 << std::uniform_int_distribution<int>(0, 7)(rng_)));
          ++flips;
        }
        if (enabled && chance()) {
          ++drops;
          continue;
        }
        out.push_back(c);
        if (enabled && chance()) {
          out.push_back(c);
          ++duplicates;
        }
      }
      if (!out.empty() && write(fds_[1 - from], out.data(), out.size()) < 0) ++write_failures;
    }
  }
  bool enabled = false;
  std::uint64_t bytes = 0, flips = 0, drops = 0, duplicates = 0, write_failures = 0;

 private:
  bool chance() { return std::uniform_real_distribution<double>(0, 1)(rng_) < rate_; }
  int fds_[2];
  double rate_;
  std::mt19937_64 rng_;
};

struct NoisyLineResult {
  std::uint64_t commands = 0, applied_changes = 0, wrong_applied = 0, faults = 0, bytes = 0;
  std::uint32_t host_malformed = 0;
};

// Host (serial backend) → shim → firmware (PtyFirmware), all on real pseudo-terminals, stepped on one thread
// for `seconds` of line time. Commands are drawn from a small set; a speed the board applies that the host
// never sent is a wrong speed.
NoisyLineResult run_noisy_line(bool check_mode, double fault_rate, double seconds, std::uint64_t seed) {
  NoisyLineResult result;
  firmware::PtyFirmware firmware;
  std::string error;
  EXPECT_TRUE(firmware.open("", error)) << error;
  const int board_side = open(firmware.device().c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
  termios tio{};
  tcgetattr(board_side, &tio);
  cfmakeraw(&tio);
  tcsetattr(board_side, TCSANOW, &tio);
  const int host_master = posix_openpt(O_RDWR | O_NOCTTY);
  grantpt(host_master);
  unlockpt(host_master);
  fcntl(host_master, F_SETFL, fcntl(host_master, F_GETFL) | O_NONBLOCK);
  const std::string host_device = ptsname(host_master);
  auto host = hal::make_serial_motor_board(host_device);
  EXPECT_TRUE(host->open(error)) << error;
  FaultyLine line(host_master, board_side, fault_rate, seed);
  std::mt19937_64 rng(seed * 7 + 1);
  std::set<std::pair<std::int16_t, std::int16_t>> sent;
  std::pair<std::int16_t, std::int16_t> applied{0, 0};
  std::uint64_t t = now_us();
  const std::uint64_t start = t, end = t + static_cast<std::uint64_t>(seconds * 1e6);
  std::uint64_t last_command = 0;
  bool configured = false;
  while (t < end) {
    t += 1000;
    if (!configured && t - start > 20000) {
      host->send_check_mode(check_mode);  // before the faults start
      host->send_enable(true);
      configured = true;
    }
    line.enabled = t - start > 300000;
    if (configured && t - last_command >= 66000) {
      last_command = t;
      const std::pair<std::int16_t, std::int16_t> command{
          static_cast<std::int16_t>(250 * std::uniform_int_distribution<int>(-8, 8)(rng)),
          static_cast<std::int16_t>(250 * std::uniform_int_distribution<int>(-8, 8)(rng))};
      sent.insert(command);
      host->send_speed(command.first, command.second);
      ++result.commands;
      if (line.enabled && t - start > 400000 && (t / 66000) % 45 == 0)
        host->send_enable(true);  // as the engine
    }
    host->poll(t);
    line.relay();
    firmware.tick(t);
    line.relay();
    const std::pair<std::int16_t, std::int16_t> now{firmware.board().reference_mradps(0),
                                                    firmware.board().reference_mradps(1)};
    if (now != applied) {
      ++result.applied_changes;
      if ((now.first != 0 || now.second != 0) && !sent.count(now)) ++result.wrong_applied;
      applied = now;
    }
  }
  result.faults = line.flips + line.drops + line.duplicates;
  result.bytes = line.bytes;
  result.host_malformed = host->stats().frames_malformed;
  host->close();
  close(board_side);
  close(host_master);
  return result;
}

TEST(NoisyLine, WithCrcNoWrongSpeedIsEverApplied) {
  // 1 % of bytes each flipped, dropped or duplicated, both ways, for 120 s of line time.
  const NoisyLineResult r = run_noisy_line(true, 0.01, 120.0, 11);
  std::printf(
      "CRC on: %llu commands, %llu bytes through the shim, %llu faults, %llu speed changes applied, "
      "%llu wrong, %u malformed frames seen by the host\n",
      (unsigned long long)r.commands, (unsigned long long)r.bytes, (unsigned long long)r.faults,
      (unsigned long long)r.applied_changes, (unsigned long long)r.wrong_applied, r.host_malformed);
  EXPECT_GT(r.faults, 500u);
  EXPECT_GT(r.applied_changes, 500u) << "most commands still get through";
  EXPECT_EQ(r.wrong_applied, 0u);
}

TEST(NoisyLine, WithoutCrcWrongSpeedsGetThrough) {
  // The same line without checks: why check_mode is on by default.
  const NoisyLineResult r = run_noisy_line(false, 0.01, 120.0, 11);
  std::printf("CRC off: %llu commands, %llu faults, %llu speed changes applied, %llu wrong\n",
              (unsigned long long)r.commands, (unsigned long long)r.faults,
              (unsigned long long)r.applied_changes, (unsigned long long)r.wrong_applied);
  EXPECT_GT(r.wrong_applied, 0u);
}

TEST(Watchdog, HostKilledMidDriveTheFirmwareStopsTheWheels) {
  const TempLink temp_link("aumer-kill");
  const std::string& link = temp_link.path;
  test::FirmwareProcess firmware(link);
  ASSERT_TRUE(std::filesystem::is_symlink(link));
  auto observer = hal::make_serial_motor_board(link);  // reads telemetry, never sends
  std::string error;
  ASSERT_TRUE(observer->open(error)) << error;
  // The host: enables and drives at 2 rad/s, renewing every 50 ms, until it is killed.
  const pid_t host = fork();
  if (host == 0) {
    const int fd = open(link.c_str(), O_WRONLY | O_NOCTTY);
    char frame[protocol::kMaxFrameBytes];
    const std::size_t n = protocol::encode_flag(frame, 'E', true, false);
    if (fd < 0 || write(fd, frame, n) < 0) _exit(1);
    for (;;) {
      const std::size_t m = protocol::encode_speed(frame, 2000, 2000, false);
      if (write(fd, frame, m) < 0) _exit(1);
      usleep(50000);
    }
  }
  const auto pump_until = [&](std::uint64_t until) {
    while (now_us() < until) {
      observer->poll(now_us());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  };
  // Driving at speed before the kill: an event, waited for at most 15 s (a loaded machine, ASan, can starve
  // the host or the firmware process for a while; the PI itself needs about 1 s).
  const auto cruising_now = [&] {
    return observer->latest() && observer->latest()->left_speed_mradps > 1800;
  };
  for (int i = 0; i < 150 && !cruising_now(); ++i)
    pump_until(now_us() + 100000);
  ASSERT_TRUE(cruising_now()) << "the firmware never reached 2 rad/s before the kill";
  const std::uint64_t killed_at = now_us();
  kill(host, SIGKILL);
  waitpid(host, nullptr, 0);
  const double cruising = observer->latest()->left_speed_mradps;
  std::uint64_t braking_at = 0, stopped_at = 0;
  while (now_us() < killed_at + 10000000 && !stopped_at) {  // a hang guard, not a timing assertion
    observer->poll(now_us());
    const auto t = observer->latest();
    if (t && t->stamp_us > killed_at && !braking_at && t->left_speed_mradps < 0.9 * cruising)
      braking_at = t->stamp_us;
    if (t && t->stamp_us > killed_at && std::abs(t->left_speed_mradps) < 50 &&
        std::abs(t->right_speed_mradps) < 50)
      stopped_at = t->stamp_us;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_NE(braking_at, 0u) << "the wheels never slowed";
  ASSERT_NE(stopped_at, 0u) << "the wheels never stopped";
  const double brake_s = (braking_at - killed_at) * 1e-6, stop_s = (stopped_at - killed_at) * 1e-6;
  std::printf(
      "host killed mid-drive at 2 rad/s: braking %.3f s later (watchdog 0.5 s), wheels still %.3f s later\n",
      brake_s, stop_s);
  // The watchdog fires 0.5 s after the last command (sent <= 50 ms before the kill), checked every control
  // period (66 ms) and seen in the next telemetry: about 0.6 s on a quiet machine, printed above. Its exact
  // timing is asserted on simulated time (firmware_test: WatchdogStopsTheWheelsWhenCommandsStop); here, on
  // the wall clock of a possibly loaded machine, only the events are: the wheels cruised until the kill, then
  // stopped, and they stay stopped with nobody commanding them (the watchdog does not re-arm by itself).
  pump_until(now_us() + 700000);
  EXPECT_LT(std::abs(observer->latest()->left_speed_mradps), 50) << "the wheels started again on their own";
  EXPECT_LT(std::abs(observer->latest()->right_speed_mradps), 50) << "the wheels started again on their own";
}

using test::SimulatedRig;

TEST(CameraFault, UnpluggedSlowsThenStopsSafelyAndRecoversWithoutARestart) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  for (; t < 4000000; t += 10000)
    rig.step_to(t);
  ASSERT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking);
  rig.robot.camera().set_unplugged(true);
  const std::uint64_t unplugged_at = t;
  std::uint64_t slowing_at = 0, stopped_at = 0, wheels_still_at = 0;
  for (; t < unplugged_at + 5000000; t += 10000) {
    rig.step_to(t);
    const auto& s = rig.engine.snapshot();
    if (!slowing_at && s.auto_state == control::AutoState::kSlowing) slowing_at = t;
    if (!stopped_at && s.auto_state == control::AutoState::kStopped) stopped_at = t;
    if (stopped_at && !wheels_still_at && s.telemetry && std::abs(s.telemetry->left_speed_mradps) < 50 &&
        std::abs(s.telemetry->right_speed_mradps) < 50)
      wheels_still_at = t;
  }
  ASSERT_NE(slowing_at, 0u);
  ASSERT_NE(stopped_at, 0u);
  ASSERT_NE(wheels_still_at, 0u);
  const auto& s = rig.engine.snapshot();
  EXPECT_EQ(s.cmd_v_mps, 0.0);
  EXPECT_EQ(s.reason, "camera down: stopped until its frames return (5 s at most)");
  EXPECT_NE(s.camera_fault.find("unplugged"), std::string::npos) << s.camera_fault;
  bool said_fault = false;  // the camera's fault is an event of its own, naming it
  for (const auto& e : s.events)
    said_fault |= e.text == "camera sim: unplugged (fault injection)";
  EXPECT_TRUE(said_fault);
  std::printf(
      "camera unplugged at 0.23 m/s: slowing after %.2f s, stopped after %.2f s, wheels still after %.2f s\n",
      (slowing_at - unplugged_at) * 1e-6, (stopped_at - unplugged_at) * 1e-6,
      (wheels_still_at - unplugged_at) * 1e-6);
  EXPECT_LE((stopped_at - unplugged_at) * 1e-6, 3.2);  // features_grace_s + 2 s at the default camera
  rig.robot.camera().set_unplugged(false);
  const std::uint64_t plugged_at = t;
  bool said_back = false;  // the recovery is an event: the last one shown must not stay "camera down"
  for (; t < plugged_at + 2000000; t += 10000) {
    rig.step_to(t);
    for (const auto& e : rig.engine.snapshot().events)
      said_back |= e.text == "autonomous: camera back: tracking";
  }
  EXPECT_EQ(rig.engine.snapshot().auto_state, control::AutoState::kTracking)
      << "resumes when the frames return";
  EXPECT_TRUE(said_back);
  EXPECT_GT(rig.engine.snapshot().cmd_v_mps, 0.2);
  EXPECT_TRUE(rig.engine.snapshot().camera_fault.empty());
}

// Steps the engine on the real clock (serial board, real pty) until an event containing `text` or
// `max_seconds` (a hang guard for a loaded machine, not a timing assertion).
bool step_until_event(app::Engine& engine, const std::string& text, double max_seconds) {
  const std::uint64_t end = now_us() + std::uint64_t(max_seconds * 1e6);
  while (now_us() < end) {
    engine.step(now_us());
    for (const auto& e : engine.snapshot().events)
      if (e.text.find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// A pseudo-terminal whose far end this test holds and never writes: a serial device that says nothing, and
// an engine on it with a file camera (a missing recording, unless named).
struct SilentPort {
  SilentPort() {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master >= 0 && grantpt(master) == 0 && unlockpt(master) == 0) path = ptsname(master);
  }
  ~SilentPort() { close_far_end(); }
  void close_far_end() {
    if (master >= 0) close(master);
    master = -1;
  }
  int master = -1;
  std::string path;  // empty when no pty could be had
};
struct EngineOnPort {
  explicit EngineOnPort(const std::string& port, const std::string& recording = "/nonexistent/recording")
      : config(config_on(port)),
        board(hal::make_serial_motor_board(port)),
        camera(hal::make_file_camera(recording, config.camera, {})),
        engine(config, *board, *camera) {}
  static app::AumerConfig config_on(const std::string& port) {
    app::AumerConfig c;
    c.motor_board.port = {app::DeviceSource::Kind::kSerial, port};
    return c;
  }
  app::AumerConfig config;
  std::unique_ptr<hal::MotorBoard> board;
  std::unique_ptr<hal::Camera> camera;
  app::Engine engine;
};

// Integrator tryout: 190 kB of garbage on the line from the board went by without a word, headless and in
// the log (the count was only in the window's status bar). Such bytes are an event, at most every 5 s.
TEST(BoardFault, NoiseOnTheLineFromTheBoardIsAnEventAtMostEveryFiveSeconds) {
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  EngineOnPort rig(port.path);
  std::string error;
  std::uint64_t t = 1000;
  ASSERT_TRUE(rig.engine.open(t, error)) << error;
  std::vector<std::string> noise_events;
  auto step_for = [&](std::uint64_t duration_us) {
    for (const std::uint64_t end = t + duration_us; t < end; t += 10000) {
      rig.engine.step(t);
      for (const auto& e : rig.engine.snapshot().events)
        if (e.text.rfind("motor board line: ", 0) == 0) noise_events.push_back(e.text);
      rig.engine.clear_events();
    }
  };
  step_for(200000);
  EXPECT_TRUE(noise_events.empty());
  const std::string garbage = "<S12><V1*00><P1234567*ZZ><S0000*00>";
  auto inject = [&] {
    ASSERT_EQ(::write(port.master, garbage.data(), garbage.size()), ssize_t(garbage.size()));
  };
  inject();
  step_for(200000);
  ASSERT_EQ(noise_events.size(), 1u);
  EXPECT_NE(noise_events[0].find("of bytes from the board made no valid frame and were dropped (noise on the "
                                 "line"),
            std::string::npos)
      << noise_events[0];
  inject();  // within 5 s: counted, said with the next
  step_for(1000000);
  EXPECT_EQ(noise_events.size(), 1u);
  step_for(4500000);
  ASSERT_EQ(noise_events.size(), 2u);
  EXPECT_GT(rig.engine.snapshot().link_stats.frames_malformed, 0u);
}

// Tryout: a port that exists and never answers (not the motor board) gave a silent, "ok" session. It is an
// event naming the port and what to check; the link never reads up.
TEST(BoardFault, APortThatNeverAnswersIsAnEventNamingIt) {
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  EngineOnPort rig(port.path);
  std::string error;
  ASSERT_TRUE(rig.engine.open(now_us(), error)) << error;
  EXPECT_TRUE(step_until_event(rig.engine, "motor board: no answer on " + port.path, 10))
      << "no event for a board that never answered";
  EXPECT_FALSE(rig.engine.snapshot().board_answered);
}

// Operator tryout: a port that echoes every byte it is sent (a loopback, a device that echoes) gave the host
// its own <S…> frames back, and the console showed "board up", drove "by hand" and took Start, with no
// telemetry at all. It is a port that never answered, and the event says what came back.
TEST(BoardFault, APortThatEchoesTheHostsFramesIsNoAnswer) {
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  ASSERT_EQ(fcntl(port.master, F_SETFL, O_NONBLOCK), 0);
  EngineOnPort rig(port.path);
  std::string error;
  ASSERT_TRUE(rig.engine.open(now_us(), error)) << error;
  const std::string named_text =
      "motor board: no answer on " + port.path + ": only frames of the host's own form";
  bool named = false;
  bool ever_up = false;
  std::size_t echoed = 0;
  for (int i = 0; i < 1000 && !named; ++i) {  // a hang guard of 10 s
    rig.engine.step(now_us());
    char buffer[512];
    for (ssize_t n; (n = ::read(port.master, buffer, sizeof buffer)) > 0;) {
      ASSERT_EQ(::write(port.master, buffer, std::size_t(n)), n);
      echoed += std::size_t(n);
    }
    ever_up = ever_up || rig.engine.snapshot().link == hal::LinkState::kUp;
    for (const auto& e : rig.engine.snapshot().events)
      named = named || e.text.find(named_text) != std::string::npos;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GT(rig.engine.snapshot().link_stats.frames_received, 0u)
      << "its <S> frames came back (" << echoed << " bytes echoed)";
  EXPECT_FALSE(ever_up) << "its own frames read as a board that answered";
  EXPECT_FALSE(rig.engine.snapshot().board_answered);
  EXPECT_TRUE(named) << rig.engine.snapshot().link_fault;
  // Its commands echoed are an echo, not noise on the line (review: both were said)
  EXPECT_GT(rig.engine.snapshot().link_stats.frames_echoed, 0u);
  for (const auto& e : rig.engine.snapshot().events)
    EXPECT_EQ(e.text.find("made no valid frame"), std::string::npos) << e.text;
}

// Integrator tryout: a board without the CRC extension (PROTOCOL.md: optional) sent telemetry without checks,
// and the console, in check mode, said "no answer … not the motor board". It names the mode instead.
TEST(BoardFault, ABoardThatAnswersWithoutChecksIsNamedAsSuch) {
  // no *XX: the frames of a board that does not check
  const std::string unchecked = "<S00000000><P0000000000000000><V2EE0F>";
  const std::string named_text = " carry no check: it did not take <K1>";
  for (const bool late : {false, true}) {  // its frames from the start, or after a silence (review: a board
                                           // booting after the port opened kept "no answer")
    SilentPort port;
    ASSERT_FALSE(port.path.empty());
    EngineOnPort rig(port.path);
    ASSERT_TRUE(rig.config.motor_board.check_mode) << "the default checks";
    std::string error;
    ASSERT_TRUE(rig.engine.open(now_us(), error)) << error;
    if (late) {
      ASSERT_TRUE(step_until_event(rig.engine, "motor board: no answer on " + port.path, 10));
    }
    bool named = false;
    for (int i = 0; i < 1000 && !named; ++i) {  // a hang guard of 10 s
      ASSERT_EQ(::write(port.master, unchecked.data(), unchecked.size()), ssize_t(unchecked.size()));
      named = step_until_event(rig.engine, "motor board: its frames on " + port.path + named_text, 0.01);
    }
    EXPECT_TRUE(named) << "its frames were there, without checks; late " << late;
    if (!late) {  // there from the start: never "no answer" (review)
      for (const auto& e : rig.engine.snapshot().events)
        EXPECT_EQ(e.text.find("no answer on"), std::string::npos) << e.text;
    }
    EXPECT_NE(rig.engine.snapshot().link_fault.find(named_text), std::string::npos)
        << rig.engine.snapshot().link_fault;
    EXPECT_EQ(rig.engine.snapshot().link_stats.frames_malformed,
              rig.engine.snapshot().link_stats.frames_unchecked)
        << "none of them was garbled";
  }
}

// Integrator tryout: a board that ignored <S> and turned its wheels at 1 rad/s under a zero command for 10 s
// went without a word, and the session ended "ok". Here, on a real pty, a board that sends the telemetry of
// wheels at 1 rad/s whatever it is told: once both wheels have been told to stop for 3 s, an event says so,
// and the session has it.
TEST(BoardFault, WheelsTurningWithNoCommandAreSaid) {
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  EngineOnPort rig(port.path);
  std::string error;
  ASSERT_TRUE(rig.engine.open(now_us(), error)) << error;
  std::int32_t counts = 0;
  bool said = false;
  for (int set = 0; set < 150 && !said; ++set) {  // a hang guard of 10 s
    char out[3 * protocol::kMaxFrameBytes];
    std::size_t n = protocol::encode_speed(out, 1000, 1000, true);
    n += protocol::encode_positions(out + n, counts, counts, true);
    n += protocol::encode_battery(out + n, 12600, 'F', true);
    counts += 2201;  // 1 rad/s for 66 ms at 33 536 counts a radian
    ASSERT_EQ(::write(port.master, out, n), ssize_t(n));
    said = step_until_event(rig.engine, "motor board: the wheels turn with no command: left +", 0.066);
  }
  ASSERT_TRUE(said);
  const app::EngineSnapshot& s = rig.engine.snapshot();
  EXPECT_TRUE(s.wheels_uncommanded);
  EXPECT_EQ(s.cmd_left_mradps, 0);
  EXPECT_EQ(s.cmd_right_mradps, 0);
  for (const auto& e : s.events) {
    if (e.text.find("with no command") != std::string::npos) {
      EXPECT_NE(e.text.find("both told to stop 3 s ago"), std::string::npos) << e.text;
    }
  }
}

// Review: a device that went away (EIO: an unplugged adapter, the far end of a pty closed) before it ever
// answered read "no answer on PORT (not the motor board, …)". It is named as gone.
TEST(BoardFault, ADeviceGoneBeforeItAnsweredIsNamedAsGoneNotSilent) {
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  EngineOnPort rig(port.path);
  std::string error;
  ASSERT_TRUE(rig.engine.open(now_us(), error)) << error;
  rig.engine.step(now_us());
  port.close_far_end();  // the next read gives EIO
  EXPECT_TRUE(step_until_event(rig.engine, "motor board: " + port.path + " went away (", 10));
  EXPECT_FALSE(step_until_event(rig.engine, "no answer on", 0.1));
  EXPECT_FALSE(rig.engine.snapshot().board_answered);
}

// Operator tryout: an arrow pressed with a board that never answered said only "the motor board link is
// down"; why (no answer on the port, or a port that does not exist) was only in the status bar's tooltip.
TEST(BoardFault, ADriveInputIgnoredForABoardThatNeverAnsweredSaysWhy) {
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  EngineOnPort rig(port.path);
  std::string error;
  std::uint64_t t = 1'000'000;  // simulated: the port stays silent, so nothing waits on bytes (review)
  ASSERT_TRUE(rig.engine.open(t, error)) << error;
  const auto said = [&](const std::string& text) {
    for (const auto& e : rig.engine.snapshot().events)
      if (e.text.find(text) != std::string::npos) return true;
    return false;
  };
  for (const std::uint64_t end = t + 5'000'000; t < end && !said("motor board: no answer on " + port.path);)
    rig.engine.step(t += 10'000);
  ASSERT_TRUE(said("motor board: no answer on " + port.path));
  rig.engine.set_motors_enabled(true);
  rig.engine.set_manual(0.2, 0.0, t);
  rig.engine.step(t += 10'000);
  EXPECT_TRUE(
      said("manual driving ignored: the motor board link is down (motor board: no answer on " + port.path));
}

// Integrator tryout: a recording of 640 × 480 frames on a 320 × 240 config was driven on without a word (the
// camera scales frames of the config's aspect ratio), while `aumer estimate` refused the same images. The
// scaling is said, once.
TEST(CameraFault, FramesScaledToTheConfiguredSizeAreSaidOnce) {
  const std::filesystem::path folder = std::filesystem::path(::testing::TempDir()) / "aumer-frames-640";
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  cv::Mat frame(480, 640, CV_8UC1);
  cv::randu(frame, 0, 255);
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(cv::imwrite((folder / ("f" + std::to_string(i) + ".png")).string(), frame));
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  EngineOnPort rig(port.path, folder.string());
  std::string error, events;
  std::uint64_t t = 1000;
  ASSERT_TRUE(rig.engine.open(t, error)) << error;
  for (int i = 0; i < 100; ++i) {
    rig.engine.step(t += 10000);
    for (const auto& e : rig.engine.snapshot().events)
      events += e.text + "\n";
    rig.engine.clear_events();
  }
  ASSERT_GE(rig.engine.snapshot().frames, 3u);
  const std::string said =
      "camera: its frames are 640x480, scaled to the configured 320x240 (camera.width, camera.height): the "
      "intrinsics hold only if that mode is the calibrated view scaled, not a crop of it; calibrate at "
      "640x480 "
      "to be sure";
  const size_t first = events.find(said);
  ASSERT_NE(first, std::string::npos) << events;
  EXPECT_EQ(events.find(said, first + 1), std::string::npos) << "said once\n" << events;
  std::filesystem::remove_all(folder);
}

// Tryout: a board missing at the start and plugged in later came up (silent → waiting → up) without an
// event, so the notice still read "link lost" beside "board up". It is said, as its first answer (operator
// tryout: "link back" for a board that had never been up).
TEST(BoardFault, ABoardFoundLaterIsALinkBack) {
  const TempLink temp_link("aumer-later");
  const std::string& link = temp_link.path;
  app::AumerConfig config;
  std::string error;
  config.motor_board.port = {app::DeviceSource::Kind::kSerial, link};
  auto board = hal::make_serial_motor_board(link);
  auto camera = hal::make_file_camera("/nonexistent/recording", config.camera, {});
  app::Engine engine(config, *board, *camera);
  ASSERT_TRUE(engine.open(now_us(), error, /*board_may_come_later=*/true)) << error;
  ASSERT_FALSE(step_until_event(engine, "link up", 1.5));
  test::FirmwareProcess late(link);  // plugged in
  EXPECT_TRUE(step_until_event(engine, "motor board answered: link up", 15));
  for (const auto& e : engine.snapshot().events) {
    EXPECT_EQ(e.text.find("link back"), std::string::npos) << e.text;
    EXPECT_EQ(e.text.find("link lost"), std::string::npos) << e.text;
  }
  EXPECT_TRUE(engine.snapshot().board_answered);
  // Its first frames, before it heard <K1>, had no check; that is a board booting, not one without checks
  // (review: it was told to set check_mode false)
  for (const auto& e : engine.snapshot().events)
    EXPECT_EQ(e.text.find("carry no check"), std::string::npos) << e.text;
}

// GIVEN the host firmware on a pty at 9600 baud WHEN the host's config says 19200 THEN, as on a serial line,
// the board is not heard ("no answer", naming the baud as a cause); at the board's own rate it answers. On a
// pty any rate had worked, so a wrong motor_board.baud could not be rehearsed (stop 38's list).
TEST(BoardFault, AHostAtAnotherBaudThanTheBoardHearsNoAnswerAsOnASerialLine) {
  for (const unsigned host_baud : {19200u, 9600u}) {
    const TempLink temp_link("aumer-baud");
    const std::string& link = temp_link.path;
    test::FirmwareProcess board_process(link, "9600");
    app::AumerConfig config;
    config.motor_board.port = {app::DeviceSource::Kind::kSerial, link};
    config.motor_board.baud = host_baud;
    auto board = hal::make_serial_motor_board(link, host_baud);
    auto camera = hal::make_file_camera("/nonexistent/recording", config.camera, {});
    app::Engine engine(config, *board, *camera);
    std::string error;
    ASSERT_TRUE(engine.open(now_us(), error)) << error;
    if (host_baud == 9600) {
      for (const std::uint64_t end = now_us() + 10000000;
           now_us() < end && !engine.snapshot().board_answered;) {
        engine.step(now_us());
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      EXPECT_TRUE(engine.snapshot().board_answered) << "at the board's own rate it answers";
      EXPECT_EQ(engine.snapshot().link, hal::LinkState::kUp);
      continue;
    }
    EXPECT_TRUE(step_until_event(engine, "another baud rate than motor_board.baud", 10));
    EXPECT_FALSE(engine.snapshot().board_answered);
    EXPECT_EQ(engine.snapshot().link, hal::LinkState::kSilent);
  }
}

// Review: a client that sets its rate through termios2 with BOTHER (some serial libraries do for every rate)
// reads back as BOTHER from cfgetospeed(), and at exactly the board's 9600 was garbled both ways. The rate is
// compared as a number now: its telemetry comes through clean.
TEST(BoardFault, AClientAtTheBoardsRateSetThroughBotherHearsItClean) {
  const TempLink temp_link("aumer-bother");
  test::FirmwareProcess board_process(temp_link.path, "9600");
  const int fd = ::open(temp_link.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  termios raw{};
  ASSERT_EQ(tcgetattr(fd, &raw), 0);
  cfmakeraw(&raw);
  ASSERT_EQ(tcsetattr(fd, TCSANOW, &raw), 0);
  ASSERT_TRUE(test::set_speed_through_bother(fd, 9600));
  EXPECT_EQ(firmware::line_output_speed_bps(fd), 9600);
  termios read_back{};
  ASSERT_EQ(tcgetattr(fd, &read_back), 0);
  // What made it a case: glibc does not read this rate as B9600.
  EXPECT_NE(cfgetospeed(&read_back), speed_t(B9600));
  // The board's telemetry, unasked, as it comes (it sends a set every 66 ms): whole frames, never a byte with
  // the top bit set (a UART at the wrong rate reads garbage).
  std::string heard;
  for (int i = 0; i < 300 && heard.find('>') == std::string::npos; ++i) {
    char buffer[256];
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n > 0) heard.append(buffer, std::size_t(n));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::close(fd);
  ASSERT_NE(heard.find('<'), std::string::npos) << "no frame in " << heard.size() << " bytes";
  for (const char c : heard)
    EXPECT_EQ(static_cast<unsigned char>(c) & 0x80, 0) << "a garbled byte among " << heard.size();
}

// Review: a board missing at the start that then turned up and stayed silent (another device, the wrong baud)
// had no "no answer": only the missing device's event was said.
TEST(BoardFault, ABoardFoundLaterThatStaysSilentIsNoAnswer) {
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  const TempLink temp_link("aumer-later-silent");
  const std::string& link = temp_link.path;
  std::filesystem::remove(link);
  EngineOnPort rig(link);
  std::string error;
  ASSERT_TRUE(rig.engine.open(now_us(), error, /*board_may_come_later=*/true)) << error;
  ASSERT_FALSE(step_until_event(rig.engine, "no answer on", 1.5));
  std::filesystem::create_symlink(port.path, link);  // plugged in, and silent
  EXPECT_TRUE(step_until_event(rig.engine, "motor board: no answer on " + link, 10));
  std::filesystem::remove(link);
  EXPECT_FALSE(rig.engine.snapshot().board_answered);
}

// Tryout: the board's <N…> refusals were counted and never shown, so a board refusing commands looked
// healthy. A refusal is an event at once, naming the frame and the reason; more within 5 s are counted into
// the next.
TEST(BoardFault, TheBoardsRefusalsAreEventsNamingTheFrameAndTheReason) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  auto refusals = [&] {
    std::vector<std::string> texts;
    for (const auto& e : rig.engine.snapshot().events)
      if (e.text.find("motor board refused") != std::string::npos) texts.push_back(e.text);
    return texts;
  };
  EXPECT_TRUE(refusals().empty()) << "a healthy board refuses nothing";
  rig.robot.board().send_watchdog(10);  // below the board's 50 ms
  for (int i = 0; i < 20; ++i)
    rig.step_to(t += 10000);
  ASSERT_EQ(refusals().size(), 1u);
  EXPECT_EQ(refusals()[0], "motor board refused 1 command; the last, <W>: out of the board's range");
  for (int k = 0; k < 3; ++k)  // three more within the next second: one event with the count, 5 s later
    rig.robot.board().send_watchdog(9000);
  for (int i = 0; i < 600; ++i)
    rig.step_to(t += 10000);
  ASSERT_EQ(refusals().size(), 2u);
  EXPECT_EQ(refusals()[1], "motor board refused 3 commands; the last, <W>: out of the board's range");
  // With the motors disabled, an unexpected refusal followed by expected <NS5>s is named as itself (review:
  // it was labelled <S>, the last of the batch).
  rig.engine.set_motors_enabled(false);
  for (int i = 0; i < 100; ++i)
    rig.step_to(t += 10000);
  rig.robot.board().send_watchdog(10);
  rig.robot.board().send_speed(100, 100);
  rig.robot.board().send_speed(100, 100);
  for (int i = 0; i < 600; ++i)
    rig.step_to(t += 10000);
  ASSERT_EQ(refusals().size(), 3u);
  EXPECT_EQ(refusals()[2], "motor board refused 1 command; the last, <W>: out of the board's range");
}

// Review: a brief fault was reported and its end never was. A fault under half a second is no event; a longer
// one is, and so is its end.
TEST(CameraFault, AFaultOverHalfASecondIsAnEventAndSoIsItsEnd) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  auto camera_events = [&] {
    std::vector<std::string> texts;
    for (const auto& e : rig.engine.snapshot().events)
      if (e.text.rfind("camera ", 0) == 0) texts.push_back(e.text);
    return texts;
  };
  for (const double unplugged_s : {0.3, 1.0}) {
    rig.robot.camera().set_unplugged(true);
    for (double s = 0; s < unplugged_s; s += 0.01)
      rig.step_to(t += 10000);
    rig.robot.camera().set_unplugged(false);
    for (int i = 0; i < 100; ++i)
      rig.step_to(t += 10000);
  }
  EXPECT_EQ(camera_events(), (std::vector<std::string>{"camera sim: unplugged (fault injection)",
                                                       "camera back: frames arriving"}));
}

// Review: a camera fault that changed within 10 s of the last one noted was never an event, so a short
// recording whose frames were skipped one by one ended without its "end of the recording" in the events.
// The session's events end with the camera's last fault.
TEST(CameraFault, TheLastFaultOfASessionIsAnEventEvenWithin10SOfTheOneBefore) {
  const std::filesystem::path folder =
      std::filesystem::path(testing::TempDir()) / ("aumer-skips-" + std::to_string(getpid()));
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  cv::imwrite((folder / "f000.png").string(), cv::Mat(240, 320, CV_8U, cv::Scalar(128)));
  for (int i = 1; i <= 30; ++i) {  // a second of frames of another size at 30 Hz
    char name[32];
    std::snprintf(name, sizeof name, "f%03d.png", i);
    cv::imwrite((folder / name).string(), cv::Mat(240, 400, CV_8U, cv::Scalar(128)));
  }
  SilentPort port;
  ASSERT_FALSE(port.path.empty());
  EngineOnPort rig(port.path, folder.string());
  std::string error;
  std::uint64_t t = 1000;
  ASSERT_TRUE(rig.engine.open(t, error)) << error;
  for (; t < 3000000; t += 10000)
    rig.engine.step(t);
  rig.engine.shutdown(t);
  std::vector<std::string> camera_events;
  for (const auto& e : rig.engine.snapshot().events)
    if (e.text.find("camera") != std::string::npos) camera_events.push_back(e.text);
  ASSERT_GE(camera_events.size(), 2u);
  EXPECT_NE(camera_events.front().find("frame is 400x240"), std::string::npos) << camera_events.front();
  EXPECT_NE(camera_events.back().find("end of the recording (30 of 31 frames skipped"), std::string::npos)
      << camera_events.back();
  std::filesystem::remove_all(folder);
}

TEST(BoardFault, LostLinkRecoversAndTheBoardIsConfiguredAgain) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  ASSERT_EQ(rig.engine.snapshot().link, hal::LinkState::kUp);
  // The cable pulled, and the board power-cycled meanwhile: it forgets enable, watchdog, gains and checks.
  rig.robot.board().set_line_cut(true);
  rig.robot.board().power_cycle_board();
  for (; t < 2000000; t += 10000)
    rig.step_to(t);
  EXPECT_EQ(rig.engine.snapshot().link, hal::LinkState::kSilent);
  EXPECT_EQ(rig.engine.snapshot().cmd_v_mps, 0.0);
  std::string reason;
  EXPECT_FALSE(rig.engine.start_auto(reason)) << "no autonomous start on a dead link";
  EXPECT_NE(reason.find("link"), std::string::npos) << reason;
  EXPECT_FALSE(rig.robot.board().board().enabled());
  rig.robot.board().set_line_cut(false);
  for (; t < 3500000; t += 10000)
    rig.step_to(t);
  EXPECT_EQ(rig.engine.snapshot().link, hal::LinkState::kUp);
  EXPECT_TRUE(rig.robot.board().board().enabled()) << "configured again once the link was back";
}

// The operator holds `v_mps` straight for `duration_us` of 10 ms steps from `t`; returns the time reached.
std::uint64_t drive_by_hand(SimulatedRig& rig, std::uint64_t t, double v_mps, std::uint64_t duration_us) {
  for (const std::uint64_t end = t + duration_us; t < end; t += 10000) {
    rig.engine.set_manual(v_mps, 0.0, t);
    rig.step_to(t);
  }
  return t;
}

// 2.5 s forward at 0.2 m/s by hand (0.5 m: the board's counters well past 0), then 1 s stopped; returns the
// time reached.
std::uint64_t drive_by_hand_then_stop(SimulatedRig& rig, std::uint64_t t) {
  return drive_by_hand(rig, drive_by_hand(rig, t, 0.2, 2500000), 0.0, 1000000);
}

// Operator tryout: a motor board that came back after a restart counts from 0 again, and its first counts
// read as a drive back to where it started: the pose leapt 0.3 m and 42°, with no event. The jump is not
// motion.
TEST(BoardFault, ABoardThatRestartedCountingFromZeroDoesNotMoveThePose) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  // GIVEN the robot driven 0.5 m up the corridor by hand, then stopped (the board's counters well past 0)
  t = drive_by_hand_then_stop(rig, t);
  const double y_before_m = rig.engine.snapshot().pose.y_m,
               heading_before = rig.engine.snapshot().pose.heading_rad;
  ASSERT_GT(y_before_m, 0.4);
  // WHEN the board restarts (its counters at 0) while the line is cut, and the line comes back
  rig.robot.board().set_line_cut(true);
  rig.robot.board().power_cycle_board();
  for (const std::uint64_t end = t + 2000000; t < end; t += 10000)
    rig.step_to(t);
  rig.robot.board().set_line_cut(false);
  for (const std::uint64_t end = t + 1500000; t < end; t += 10000)
    rig.step_to(t);
  // THEN the pose is where the robot stood, and the log says what happened
  ASSERT_EQ(rig.engine.snapshot().link, hal::LinkState::kUp);
  EXPECT_NEAR(rig.engine.snapshot().pose.y_m, y_before_m, 0.01);
  EXPECT_NEAR(rig.engine.snapshot().pose.heading_rad, heading_before, 0.5 * M_PI / 180);
  EXPECT_NEAR(rig.engine.snapshot().pose.y_m, rig.pose().y_m, 0.05) << "odometry still agrees with the truth";
  std::vector<std::string> texts;
  for (const auto& event : rig.engine.snapshot().events)
    texts.push_back(event.text);
  auto said = [&](const std::string& part) {
    return std::any_of(texts.begin(), texts.end(),
                       [&](const auto& text) { return text.find(part) != std::string::npos; });
  };
  EXPECT_TRUE(said("motor board link lost"));
  EXPECT_TRUE(said("motor board link back"));
  EXPECT_TRUE(said("counters restarted from 0")) << "the restart is named";
  // AND a restart with the line connected (a reset: the host, in check mode, hears no checked telemetry
  // until it configures the board again, or sees the counters' impossible jump) is named too, and the board,
  // which forgot that it was enabled, is configured again
  t = drive_by_hand_then_stop(rig, t);
  const double y_second_m = rig.engine.snapshot().pose.y_m;
  ASSERT_GT(y_second_m, y_before_m + 0.4);
  rig.robot.board().power_cycle_board();
  for (const std::uint64_t end = t + 1500000; t < end; t += 10000)
    rig.step_to(t);
  EXPECT_NEAR(rig.engine.snapshot().pose.y_m, y_second_m, 0.01);
  EXPECT_EQ(
      std::count_if(rig.engine.snapshot().events.begin(), rig.engine.snapshot().events.end(),
                    [](const auto& event) { return event.text.find("wheel counters") != std::string::npos; }),
      2);
  EXPECT_TRUE(rig.robot.board().board().enabled()) << "configured again after the restart";
}

// Without check mode the host hears a reset board's telemetry at once, with no silence: its counters' jump,
// more than the wheels can turn in a telemetry period, is what gives the restart away.
TEST(BoardFault, AQuickResetWithoutChecksIsSeenByTheCountersImpossibleJump) {
  app::AumerConfig config;
  config.motor_board.check_mode = false;
  SimulatedRig rig(config, app::SimSetup::from(config));
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  t = drive_by_hand_then_stop(rig, t);
  const double y_before_m = rig.engine.snapshot().pose.y_m;
  ASSERT_GT(y_before_m, 0.4);
  rig.robot.board().power_cycle_board();
  for (const std::uint64_t end = t + 1000000; t < end; t += 10000)
    rig.step_to(t);
  EXPECT_NEAR(rig.engine.snapshot().pose.y_m, y_before_m, 0.01);
  EXPECT_EQ(rig.engine.snapshot().link, hal::LinkState::kUp) << "no silence";
  bool named = false;
  for (const auto& event : rig.engine.snapshot().events)
    named = named || event.text.find("counters jumped") != std::string::npos;
  EXPECT_TRUE(named);
  EXPECT_TRUE(rig.robot.board().board().enabled())
      << "the reset board, which forgot it was enabled, is configured again";
  // AND a reset during autonomous driving stops it (review: configured again, the board drove on)
  std::string reason;
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  for (const std::uint64_t end = t + 1000000; t < end; t += 10000)
    rig.step_to(t);
  ASSERT_EQ(rig.engine.snapshot().mode, control::Mode::kAuto);
  rig.robot.board().power_cycle_board();
  for (const std::uint64_t end = t + 500000; t < end; t += 10000)
    rig.step_to(t);
  EXPECT_EQ(rig.engine.snapshot().mode, control::Mode::kManual);
  EXPECT_EQ(rig.engine.snapshot().cmd_v_mps, 0.0);
  EXPECT_EQ(rig.engine.snapshot().reason,
            "the motor board's wheel counters jumped (most likely it restarted)");
  EXPECT_NEAR(rig.engine.snapshot().pose.y_m, rig.pose().y_m, 0.05) << "odometry still agrees with the truth";
}

TEST(EngineLoad, TenSimulatedMinutesAt30HzCameraAnd100HzControlKeepMemoryFlat) {
  // Memory is the assertion here; the engine's step times (wall clock, the plant's rendering excluded) are
  // printed. The deadline itself is checked by build/tests/aumer_engine_bench on thread CPU time.
  auto rss_kb = [] {
    std::ifstream statm("/proc/self/statm");
    long pages = 0, resident = 0;
    statm >> pages >> resident;
    return resident * (sysconf(_SC_PAGESIZE) / 1024);
  };
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  std::string reason;
  ASSERT_TRUE(rig.engine.start_auto(reason)) << reason;
  long rss_after_warmup = 0;
  double worst_step_s = 0;
  std::uint64_t over_deadline = 0, steps = 0;
  const std::uint64_t end = t + 600000000ull;
  for (; t < end; t += 10000) {
    rig.advance_world(t);  // the plant's physics, firmware and rendering, outside the engine's step
    const auto started = std::chrono::steady_clock::now();
    rig.engine.step(t);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    worst_step_s = std::max(worst_step_s, took);
    over_deadline += took > 0.010;
    ++steps;
    if (steps == 6000) rss_after_warmup = rss_kb();  // after one minute
  }
  const long rss_end = rss_kb();
  const auto& s = rig.engine.snapshot();
  std::printf(
      "10 simulated minutes: %llu steps, %llu frames (%llu with a pose), worst step %.2f ms, "
      "%llu steps over the 10 ms period, RSS %ld -> %ld kB, %.1f m driven\n",
      (unsigned long long)steps, (unsigned long long)s.frames, (unsigned long long)s.frames_ok,
      worst_step_s * 1e3, (unsigned long long)over_deadline, rss_after_warmup, rss_end, rig.pose().y_m);
  EXPECT_LT(rss_end - rss_after_warmup, 8 * 1024) << "memory grows with time";
  EXPECT_EQ(s.mode, control::Mode::kAuto);
  EXPECT_GT(s.frames_ok, 0.98 * s.frames);
  EXPECT_GT(rig.pose().y_m, 100.0) << "it drove the whole time";
  EXPECT_LT(std::abs(rig.pose().x_m), 0.05);
}

// Integrator tryout: the console stopped (kill -STOP) for 3 s while driving; the board's watchdog braked the
// robot, and at the resume it drove off again with no event, the summary's worst step 12 ms. The gap
// between two steps is now an event and a count.
TEST(HostStall, AGapBetweenStepsIsAnEventThatSaysTheWatchdogBraked) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  t = drive_by_hand(rig, t, 0.2, 1000000);
  rig.engine.clear_events();
  const std::uint32_t watchdog_stops = rig.robot.board().board().counters().watchdog_stops;
  t += 3000000;  // the host does not run: no step, no command; the board goes on
  rig.advance_world(t);
  EXPECT_EQ(rig.robot.board().board().counters().watchdog_stops, watchdog_stops + 1);
  rig.engine.step(t);
  const app::EngineSnapshot& s = rig.engine.snapshot();
  EXPECT_EQ(s.stalls, 1u);
  EXPECT_NEAR(s.longest_step_gap_s, 3.01, 1e-9);
  bool said = false;
  for (const auto& e : s.events)
    said |= e.text.find(
                "no control step for 3.01 s (the host stalled): no command meanwhile, so the "
                "board's watchdog braked the wheels") != std::string::npos;
  EXPECT_TRUE(said) << "the stall is an event";
  // Steps at the control rate are no stall.
  for (const std::uint64_t end = t + 1000000; t < end; t += 10000)
    rig.step_to(t);
  EXPECT_EQ(rig.engine.snapshot().stalls, 1u);
  EXPECT_LT(rig.engine.snapshot().longest_step_gap_s, 3.02);
}

// Review: the watchdog is named only when something was driving; a robot at rest says so.
TEST(HostStall, AStallStandingStillSaysNothingWasDriving) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  rig.engine.clear_events();
  t += 1000000;
  rig.advance_world(t);
  rig.engine.step(t);
  bool said = false;
  for (const auto& e : rig.engine.snapshot().events)
    said |= e.text == "no control step for 1.01 s (the host stalled): nothing was driving";
  EXPECT_TRUE(said);
  EXPECT_EQ(rig.engine.snapshot().stalls, 1u);
}

// Forward by hand for a second, then only the board → host wire cut (commands still arrive), driving on
// until the engine reads the link lost; returns the time reached. The board is driving then.
std::uint64_t drive_until_the_telemetry_is_lost(SimulatedRig& rig, std::uint64_t t) {
  t = drive_by_hand(rig, t, 0.2, 1000000);
  EXPECT_GT(rig.robot.board().board().reference_mradps(0), 0);
  rig.robot.board().set_telemetry_cut(true);
  while (rig.engine.snapshot().link == hal::LinkState::kUp)
    t = drive_by_hand(rig, t, 0.2, 10000);
  return t;
}

// Integrator tryout: with only the board's telemetry lost, the host stopped sending <S> at "link lost" and
// the wheels ran on until the board's watchdog, half a second later. One zero goes out at the loss.
TEST(BoardFault, ALostLinkSendsOneZeroThatABoardStillListeningTakes) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  const firmware::Board& board = rig.robot.board().board();
  const std::uint32_t watchdog_stops = board.counters().watchdog_stops;
  t = drive_until_the_telemetry_is_lost(rig, t);
  rig.step_to(t += 10000);  // the zero on the wire, before the board's watchdog (0.5 s) could have stopped it
  EXPECT_EQ(board.reference_mradps(0), 0) << "the board took the zero";
  EXPECT_EQ(board.reference_mradps(1), 0);
  EXPECT_EQ(board.counters().watchdog_stops, watchdog_stops) << "not the watchdog's stop";
}

// Review: with the link down at the quit, <E0> must not go out (a board that only cannot be heard would let
// its wheels coast), yet the robot must brake: the zero, the 50 ms watchdog and silence reach it, and its
// watchdog stop brakes the wheels to rest. Run by the runner's own shutdown, on the simulated clock.
TEST(Shutdown, WithOnlyTheTelemetryLostTheBoardBrakesToRestAndIsNotDisabled) {
  SimulatedRig rig;
  std::uint64_t t = rig.settle();
  ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
  t = drive_until_the_telemetry_is_lost(rig, t);
  const firmware::Board& board = rig.robot.board().board();
  ASSERT_GT(std::abs(board.measured_mradps(0)), 100) << "the quit comes with the wheels still turning";
  app::SimulatedClock clock(t, [&](std::uint64_t until) { rig.advance_world(until); });
  app::EngineRunner runner(rig.engine, clock, 100.0);
  std::string last_event;
  runner.add_observer([&](const app::EngineSnapshot& s) {
    for (const auto& e : s.events)
      last_event = e.text;
  });
  runner.run_until([](std::uint64_t) { return false; });  // the quit
  EXPECT_NE(last_event.find("motors left on to the board's watchdog"), std::string::npos) << last_event;
  rig.advance_world(clock.now_us() + 100000);
  EXPECT_TRUE(board.watchdog_stopped()) << "its watchdog, set to 50 ms with the stop, has braked by 0.1 s";
  rig.advance_world(clock.now_us() + 2000000);
  EXPECT_TRUE(board.enabled()) << "no <E0>: it would have let the wheels coast";
  EXPECT_TRUE(board.watchdog_stopped()) << "braked by its watchdog";
  EXPECT_LE(std::abs(board.measured_mradps(0)), 10) << "at rest";
  EXPECT_LE(std::abs(board.measured_mradps(1)), 10);
}

// Review: braking through the PI with zero references was slower than coasting under the thesis' gains (Kc 2,
// Ki 1: 0.165 m, still turning after 3 s). The shutdown brakes by the board's watchdog stop instead: at rest
// well within the 3 s, with either preset's gains, and then the motors off.
TEST(Shutdown, AQuitBrakesToRestWithTheThesisGainsAsWithAumers) {
  for (const char* gains : {"aumer", "thesis"}) {
    app::AumerConfig config;
    if (std::string(gains) == "thesis") config.motor_board.kc = 2, config.motor_board.ki = 1;
    SimulatedRig rig(config, app::SimSetup::from(config));
    std::uint64_t t = rig.settle();
    ASSERT_TRUE(rig.open_error.empty()) << rig.open_error;
    t = drive_by_hand(rig, t, 0.2, 2000000);
    ASSERT_GT(rig.engine.snapshot().cmd_v_mps, 0.15) << gains;
    const double y_at_quit_m = rig.pose().y_m;
    app::SimulatedClock clock(t, [&](std::uint64_t until) { rig.advance_world(until); });
    app::EngineRunner runner(rig.engine, clock, 100.0);
    runner.run_until([](std::uint64_t) { return false; });
    const double braked_s = (clock.now_us() - t) * 1e-6;
    EXPECT_LT(braked_s, 1.5) << gains;
    const double y_at_rest_m = rig.pose().y_m;
    rig.advance_world(clock.now_us() + 2000000);
    EXPECT_FALSE(rig.robot.board().board().enabled()) << gains << ": the motors off once at rest";
    EXPECT_LT(y_at_rest_m - y_at_quit_m, 0.06) << gains;
    EXPECT_LT(rig.pose().y_m - y_at_rest_m, 0.002) << gains << ": at rest when the motors went off";
  }
}

}  // namespace
}  // namespace aumer

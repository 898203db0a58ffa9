// The hal motor-board backends: the serial backend against the real host firmware over a real pty, and the
// in-process board (same firmware code) in simulated time.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>
#include <vector>

#include "firmware/host/pty_link.h"
#include "hal/motor_board.h"
#include "hal/power_monitor.h"
#include "hal/sim_motor_board.h"
#include "hal/usb_devices.h"
#include "tests/support.h"

namespace aumer::hal {
namespace {

using test::FirmwareProcess;
using test::now_us;
using test::TempLink;

// Polls the board for `seconds` of wall-clock time.
void pump(MotorBoard& board, double seconds, std::function<void()> every_100ms = {}) {
  const std::uint64_t end = now_us() + std::uint64_t(seconds * 1e6);
  std::uint64_t next = 0;
  while (now_us() < end) {
    board.poll(now_us());
    if (every_100ms && now_us() >= next) {
      every_100ms();
      next = now_us() + 100000;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

// Polls the board until `done()` holds or `max_seconds` of wall-clock time passed (a hang guard: a busy
// machine may starve this process or the firmware's for a while, so a fixed wait would be a timing
// assertion).
bool pump_until(MotorBoard& board, const std::function<bool()>& done, double max_seconds,
                std::function<void()> every_100ms = {}) {
  for (int i = 0; i < int(max_seconds * 10) && !done(); ++i)
    pump(board, 0.1, every_100ms);
  return done();
}

TEST(SerialMotorBoard, DrivesTheHostFirmwareOverAPseudoTerminal) {
  const TempLink temp_link("aumer-fw");
  const std::string& link = temp_link.path;
  FirmwareProcess firmware(link);
  ASSERT_TRUE(std::filesystem::is_symlink(link));
  auto board = make_serial_motor_board(link);
  std::string error;
  ASSERT_TRUE(board->open(error)) << error;
  board->send_identify();
  ASSERT_TRUE(pump_until(
      *board, [&] { return board->identified_version() && board->latest(); }, 10));
  EXPECT_EQ(*board->identified_version(), 1);
  EXPECT_EQ(board->link_state(now_us()), LinkState::kUp);
  ASSERT_TRUE(board->latest());
  EXPECT_EQ(board->latest()->battery_state, 'F');

  // Enable, drive both wheels at 1 rad/s, renewing the command, until the wheels are at speed (an event, not
  // a fixed wait: a busy machine may stall this process past the board's watchdog, which then restarts the
  // loop).
  board->send_enable(true);
  const auto at_speed = [&] {
    const auto t = board->latest();
    return t && std::abs(t->left_speed_mradps - 1000) <= 40 && std::abs(t->right_speed_mradps - 1000) <= 40;
  };
  pump(*board, 1.0, [&] { board->send_speed(1000, 1000); });
  for (int i = 0; i < 90 && !at_speed(); ++i)  // at most 9 s more
    pump(*board, 0.1, [&] { board->send_speed(1000, 1000); });
  ASSERT_TRUE(board->latest());
  EXPECT_NEAR(board->latest()->left_speed_mradps, 1000, 40);
  EXPECT_NEAR(board->latest()->right_speed_mradps, 1000, 40);
  const std::int32_t counts = board->latest()->left_counts;
  EXPECT_GT(counts, 33536 / 20);  // the encoders count: > 1/20 rev (0.31 rad) by the time it is at 1 rad/s

  // An out-of-range reference is refused and counted.
  board->send_speed(20000, 0);
  EXPECT_TRUE(pump_until(
      *board, [&] { return board->stats().last_rejected_id == 'S'; }, 10));
  EXPECT_EQ(board->stats().last_rejected_id, 'S');
  EXPECT_EQ(board->stats().last_rejection, protocol::Reject::kOutOfRange);

  // Silence: the firmware's watchdog stops the wheels (waited for, at most 10 s).
  pump(*board, 1.2);
  for (int i = 0; i < 88 && std::abs(board->latest()->left_speed_mradps) > 40; ++i)
    pump(*board, 0.1);
  EXPECT_NEAR(board->latest()->left_speed_mradps, 0, 40);

  // CRC mode: both ends switch, telemetry keeps flowing and parses (at most 5 s for four more frames).
  const auto received_before = board->stats().frames_received;
  board->send_check_mode(true);
  pump(*board, 0.4);
  for (int i = 0; i < 46 && board->stats().frames_received <= received_before + 3; ++i)
    pump(*board, 0.1);
  EXPECT_GT(board->stats().frames_received, received_before + 3);
  EXPECT_EQ(board->link_state(now_us()), LinkState::kUp);

  // SIGTERM: exit 0, link removed, and the backend sees the link go silent or closed.
  EXPECT_EQ(firmware.terminate(), 0);
  EXPECT_FALSE(std::filesystem::exists(link));
  EXPECT_TRUE(pump_until(
      *board, [&] { return board->link_state(now_us()) != LinkState::kUp; }, 10));
}

TEST(SerialMotorBoard, AdapterUnpluggedAndPluggedBackRecoversWithoutARestart) {
  const TempLink temp_link("aumer-replug");
  const std::string& link = temp_link.path;
  auto board = make_serial_motor_board(link);
  std::string error;
  {
    FirmwareProcess first(link);
    ASSERT_TRUE(board->open(error)) << error;
    ASSERT_TRUE(pump_until(
        *board, [&] { return board->link_state(now_us()) == LinkState::kUp; }, 10));
    EXPECT_EQ(first.terminate(), 0);  // the device disappears, as an unplugged USB-serial adapter does
  }
  EXPECT_TRUE(pump_until(
      *board, [&] { return board->link_state(now_us()) != LinkState::kUp; }, 10));
  EXPECT_EQ(board->link_state(now_us()), LinkState::kSilent) << "lost, not closed: it is being retried";
  FirmwareProcess second(link);  // plugged back (a new pty behind the same name)
  EXPECT_TRUE(pump_until(
      *board, [&] { return board->link_state(now_us()) == LinkState::kUp; }, 15));
  board->send_identify();
  EXPECT_TRUE(pump_until(
      *board, [&] { return bool(board->identified_version()); }, 10));
}

// A board missing when the console starts (not plugged in yet) is taken up once it appears, as after an
// unplug: the window opens with the link lost instead of the console ending.
TEST(SerialMotorBoard, ABoardMissingAtTheStartIsTakenUpOnceItAppears) {
  const TempLink temp_link("aumer-late");
  const std::string& link = temp_link.path;
  auto board = make_serial_motor_board(link);
  std::string error;
  ASSERT_FALSE(board->open(error));
  EXPECT_NE(error.find(link), std::string::npos) << error;
  board->retry_later();
  EXPECT_TRUE(pump_until(
      *board, [&] { return board->link_state(now_us()) == LinkState::kSilent; }, 5));
  FirmwareProcess late(link);  // plugged in
  EXPECT_TRUE(pump_until(
      *board, [&] { return board->link_state(now_us()) == LinkState::kUp; }, 15));
}

// Integrator tryout: two consoles on one port both ran "ok", each reading half of the telemetry. The second
// is refused, naming the port as in use; once the first lets go, the port is free again.
TEST(SerialMotorBoard, APortInUseByAnotherProgramIsRefused) {
  const TempLink temp_link("aumer-shared");
  const std::string& link = temp_link.path;
  FirmwareProcess firmware(link);
  auto first = make_serial_motor_board(link), second = make_serial_motor_board(link);
  std::string error;
  ASSERT_TRUE(first->open(error)) << error;
  EXPECT_FALSE(second->open(error));
  EXPECT_NE(error.find(link + ": in use by another program"), std::string::npos) << error;
  first->close();
  EXPECT_TRUE(second->open(error)) << error;
}

// Review: a device back but held by another program says so beside why it went away, the same text at every
// retry (a first version added a clause a second).
TEST(SerialMotorBoard, ADeviceBackButInUseSaysSoOnceNotGrowing) {
  const TempLink temp_link("aumer-back");
  const std::string& link = temp_link.path;
  auto board = make_serial_motor_board(link), other = make_serial_motor_board(link);
  std::string error;
  {
    FirmwareProcess first(link);
    ASSERT_TRUE(board->open(error)) << error;
    ASSERT_TRUE(pump_until(
        *board, [&] { return board->link_state(now_us()) == LinkState::kUp; }, 10));
    first.terminate();  // gone
  }
  ASSERT_TRUE(pump_until(
      *board, [&] { return !board->device_fault().empty(); }, 10));
  FirmwareProcess second(link);  // back, and taken by another program first
  ASSERT_TRUE(other->open(error)) << error;
  ASSERT_TRUE(pump_until(
      *board, [&] { return board->device_fault().find("reopening") != std::string::npos; }, 10));
  const std::string said = board->device_fault();
  EXPECT_NE(said.find(" went away ("), std::string::npos) << said;
  EXPECT_NE(said.find("; reopening: " + link + ": in use by another program"), std::string::npos) << said;
  pump(*board, 2.5);  // two more retries
  EXPECT_EQ(board->device_fault(), said);
}

// A pseudo-terminal held by this test, as aumer-firmware holds one: the far end (master) and its path.
struct HeldPty {
  HeldPty() {
    master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (master >= 0 && grantpt(master) == 0 && unlockpt(master) == 0) path = ptsname(master);
  }
  ~HeldPty() { close_far_end(); }
  void close_far_end() {
    if (master >= 0) ::close(master);
    master = -1;
  }
  std::size_t bytes_waiting() const {
    char buffer[256];
    std::size_t total = 0;
    for (ssize_t n; (n = ::read(master, buffer, sizeof buffer)) > 0;)
      total += std::size_t(n);
    return total;
  }
  int master = -1;
  std::string path;
};

// Opens ptys (held in `held`) until one gets `number`, as the next terminal would after the firmware's closed
// (the kernel hands out the lowest free number); null when none did (a parallel test has it).
HeldPty* a_new_pty_numbered(const std::string& number, std::vector<std::unique_ptr<HeldPty>>& held) {
  while (held.size() < 16 && (held.empty() || held.back()->path != number))
    held.push_back(std::make_unique<HeldPty>());
  return held.back()->path == number ? held.back().get() : nullptr;
}

// A restarted aumer-firmware makes its link again (here to `pty`, the same number): the board takes it up
// and its frames reach it.
void expect_taken_up_through_the_link_made_again(MotorBoard& board, const std::string& link, HeldPty& pty) {
  std::filesystem::remove(link);
  std::filesystem::create_symlink(pty.path, link);
  EXPECT_TRUE(pump_until(
      board, [&] { return board.device_fault().empty(); }, 10, [&] { board.send_speed(0, 0); }));
  pump(board, 0.2, [&] { board.send_speed(0, 0); });
  EXPECT_GT(pty.bytes_waiting(), 0u);
  std::filesystem::remove(link);
}

// Integrator tryout: after kill -KILL of aumer-firmware its link still named /dev/pts/N, and the console
// reopened that path every second; the kernel gives the number to the next pty opened (a terminal, an SSH
// session), which would be put in raw mode and sent speed frames. Through an unchanged link, or named by its
// number, a pty created since is refused; a link replaced (a restarted aumer-firmware) is followed.
void expect_a_reused_number_is_refused(bool via_link) {
  const TempLink temp_link("aumer-reused");
  const std::string& link = temp_link.path;
  std::filesystem::remove(link);
  auto first = std::make_unique<HeldPty>();
  ASSERT_FALSE(first->path.empty());
  const std::string number = first->path;
  if (via_link) std::filesystem::create_symlink(number, link);
  const std::string port = via_link ? link : number;
  auto board = make_serial_motor_board(port);
  std::string error;
  ASSERT_TRUE(board->open(error)) << error;
  board->send_speed(0, 0);
  pump(*board, 0.05);  // the pty's creation time and the next one's differ by more than the clock's tick
  EXPECT_GT(first->bytes_waiting(), 0u) << "the board's frames reach the firmware's end";
  // WHEN the firmware is killed (its end closes; nothing removes the link)
  first.reset();
  ASSERT_TRUE(pump_until(
      *board, [&] { return !board->device_fault().empty(); }, 10));
  // AND the next pty opened gets its number (the kernel hands out the lowest free one)
  std::vector<std::unique_ptr<HeldPty>> others;
  HeldPty* const taker = a_new_pty_numbered(number, others);
  if (!taker) GTEST_SKIP() << "no new pty got " << number << " (a parallel test has it)";
  HeldPty& stranger = *taker;
  termios before{};
  const int stranger_side = ::open(number.c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(stranger_side, 0);
  tcgetattr(stranger_side, &before);
  // THEN two retries later it is not opened: nothing written to it, its mode untouched, and the fault says
  // why
  pump(*board, 2.5, [&] { board->send_speed(100, 100); });
  EXPECT_EQ(stranger.bytes_waiting(), 0u);
  termios after{};
  tcgetattr(stranger_side, &after);
  EXPECT_EQ(after.c_lflag, before.c_lflag) << "not put in raw mode";
  const std::string said = board->device_fault();
  EXPECT_NE(said.find(port + " went away ("), std::string::npos) << said;
  EXPECT_NE(
      said.find(via_link
                    ? "; it still points at " + number + ", a new pseudo-terminal that is not the board's"
                    : "; " + number + " is now a new pseudo-terminal, not the board's: not reopened"),
      std::string::npos)
      << said;
  EXPECT_NE(board->link_state(now_us()), LinkState::kUp);
  if (via_link) {
    // WHEN aumer-firmware starts again on the link (it replaces the link, even to the same number)
    expect_taken_up_through_the_link_made_again(*board, link, stranger);
  }
  ::close(stranger_side);
}

TEST(SerialMotorBoard, AKilledFirmwaresPtyNumberGivenToAnotherProgramIsNotReopenedThroughItsLink) {
  expect_a_reused_number_is_refused(true);
}

TEST(SerialMotorBoard, APtyNamedByItsNumberIsNotReopenedOnceTheNumberIsAnotherPtys) {
  expect_a_reused_number_is_refused(false);
}

// The same at the start: a console started after the firmware was killed finds its link naming a pty made
// after the link, someone else's; it is refused, and taken once the firmware makes its link again. A link to
// a link is judged by the last one, which names the pty.
TEST(SerialMotorBoard, ALinkToAPtyNewerThanTheLinkIsRefusedAtTheStart) {
  const TempLink temp_link("aumer-stale");
  const std::string& link = temp_link.path;
  std::filesystem::remove(link);
  auto killed = std::make_unique<HeldPty>();
  ASSERT_FALSE(killed->path.empty());
  const std::string number = killed->path;
  std::filesystem::create_symlink(number, link);  // the firmware's pty, then its link
  const std::string fixed = link + "-fixed";      // and a user's own link to that link, made once
  std::filesystem::remove(fixed);
  std::filesystem::create_symlink(link, fixed);
  // The firmware ran a while: the next pty is made more than the rule's slack (firmware::kLinkSlackS, for
  // links kept in whole seconds) after the link.
  std::this_thread::sleep_for(std::chrono::milliseconds(1000 * firmware::kLinkSlackS + 1200));
  killed.reset();  // killed: the link stays
  std::vector<std::unique_ptr<HeldPty>> others;
  HeldPty* const taker = a_new_pty_numbered(number, others);
  if (!taker) GTEST_SKIP() << "no new pty got " << number << " (a parallel test has it)";
  HeldPty& stranger = *taker;
  auto board = make_serial_motor_board(link);
  std::string error;
  EXPECT_FALSE(board->open(error));
  EXPECT_NE(error.find(link + " points at " + number + ", a pseudo-terminal made "), std::string::npos)
      << error;
  EXPECT_NE(error.find(" s after the link: most likely the program that made the link is gone"),
            std::string::npos)
      << error;
  board->retry_later();
  pump(*board, 1.2, [&] { board->send_speed(100, 100); });
  EXPECT_EQ(stranger.bytes_waiting(), 0u);
  EXPECT_NE(board->device_fault().find("s after the link"), std::string::npos) << board->device_fault();
  // WHEN the firmware makes its link again (to its new pty: here the same number, held by this test), the
  // user's older link to it opens: judged by the link that names the pty
  std::filesystem::remove(link);
  std::filesystem::create_symlink(number, link);
  auto through_fixed = make_serial_motor_board(fixed);
  EXPECT_TRUE(through_fixed->open(error)) << error;
  through_fixed->close();
  std::filesystem::remove(fixed);
  expect_taken_up_through_the_link_made_again(*board, link, stranger);
}

TEST(SerialMotorBoard, MissingDeviceIsNamed) {
  auto board = make_serial_motor_board("/dev/does-not-exist");
  std::string error;
  EXPECT_FALSE(board->open(error));
  EXPECT_NE(error.find("/dev/does-not-exist"), std::string::npos);
}

TEST(SimMotorBoard, RunsTheFirmwareInSimulatedTime) {
  SimMotorBoard board;
  std::string error;
  ASSERT_TRUE(board.open(error));
  std::uint64_t t = 1000;
  board.send_enable(true);
  for (int k = 0; k < 30; ++k) {  // 3 s of simulated time, no waiting
    board.send_speed(1000, -500);
    t += 100000;
    board.advance_to(t);
  }
  ASSERT_TRUE(board.latest());
  EXPECT_NEAR(board.latest()->left_speed_mradps, 1000, 30);
  EXPECT_NEAR(board.latest()->right_speed_mradps, -500, 30);
  EXPECT_EQ(board.link_state(t), LinkState::kUp);
  EXPECT_NEAR(board.port().drive_train().left_speed_radps(), 1.0, 0.03);
}

TEST(PowerMonitor, ReportsTheBoardsBatteryAndRefusesDrivingWhenEmpty) {
  SimMotorBoard board;
  std::string error;
  ASSERT_TRUE(board.open(error));
  const PowerMonitor monitor(board);
  board.advance_to(1000);                    // starts the simulated clock
  EXPECT_FALSE(monitor.status(1000).known);  // no telemetry yet
  board.advance_to(300000);
  PowerStatus status = monitor.status(300000);
  ASSERT_TRUE(status.known);
  EXPECT_EQ(status.state, 'F');
  EXPECT_GT(status.voltage_v, 12.0);
  EXPECT_TRUE(status.may_drive);
  EXPECT_FALSE(status.warning);
  board.port().battery().set_state_of_charge(0.0);
  board.advance_to(600000);
  status = monitor.status(600000);
  EXPECT_EQ(status.state, 'E');
  EXPECT_TRUE(status.warning);
  EXPECT_FALSE(status.may_drive);
  EXPECT_NE(status.describe().find("EMPTY"), std::string::npos);
  // Telemetry older than a second is not trusted.
  EXPECT_FALSE(monitor.status(5000000).known);
}

}  // namespace
}  // namespace aumer::hal

namespace aumer::hal {
namespace {

TEST(UsbDevices, ClassifiesCamerasAndSerialBridges) {
  EXPECT_EQ(classify_usb(0x046D, 0xEF, {0x0E, 0x0E, 0x01}), UsbKind::kCamera);  // a UVC webcam with audio
  EXPECT_EQ(classify_usb(0x2341, 0x02, {0x02, 0x0A}), UsbKind::kSerial);        // CDC ACM (an Arduino)
  EXPECT_EQ(classify_usb(0x0403, 0x00, {0xFF}), UsbKind::kSerial);              // FTDI FT232R
  EXPECT_EQ(classify_usb(0x10C4, 0x00, {0xFF}), UsbKind::kSerial);              // CP2102
  EXPECT_EQ(classify_usb(0x1234, 0x00, {0xFF}), UsbKind::kOther);               // some vendor-class gadget
  EXPECT_EQ(classify_usb(0x046D, 0x00, {0x03}), UsbKind::kOther);               // a mouse
}

// Integrator tryout: in a container without USB, `aumer devices` said "no USB cameras or USB-serial bridges
// attached" and watched for hot-plug events that could never come. Without a bus to see it says so.
TEST(UsbDevices, NoBusToSeeIsSaidNotNothingAttached) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(testing::TempDir()) / "usb_roots";
  fs::remove_all(root);
  fs::create_directories(root / "dev");
  EXPECT_FALSE(usb_bus_visible({(root / "sys/bus/usb").string(), (root / "dev/bus/usb").string()}));
  fs::create_directories(root / "dev/bus/usb");
  EXPECT_TRUE(usb_bus_visible({(root / "sys/bus/usb").string(), (root / "dev/bus/usb").string()}));
  // and the watcher on this machine follows it
  UsbWatcher watcher;
  std::string error;
  const bool opened = watcher.open(error);
  if (!usb_bus_visible()) {
    EXPECT_FALSE(opened);
    EXPECT_NE(error.find("no USB bus visible here"), std::string::npos) << error;
  } else {
    EXPECT_EQ(error.find("no USB bus visible here"), std::string::npos) << "a bus is there: " << error;
  }
}

TEST(UsbDevices, FindsTheDeviceNodeInSysfs) {
  namespace fs = std::filesystem;
  const fs::path sysfs = fs::path(testing::TempDir()) / "sysfs_usb";
  fs::remove_all(sysfs);
  fs::create_directories(sysfs / "1-1.2" / "1-1.2:1.0" / "video4linux" / "video2");
  fs::create_directories(sysfs / "1-1.2" / "1-1.2:1.0" / "video4linux" / "video3");
  fs::create_directories(sysfs / "1-3" / "1-3:1.0" / "ttyUSB0" / "tty" / "ttyUSB0");
  fs::create_directories(sysfs / "2-1" / "2-1:1.0" / "tty" / "ttyACM1");
  EXPECT_EQ(usb_device_node(sysfs.string(), "1-1.2", UsbKind::kCamera), "/dev/video2");
  EXPECT_EQ(usb_device_node(sysfs.string(), "1-3", UsbKind::kSerial), "/dev/ttyUSB0");
  EXPECT_EQ(usb_device_node(sysfs.string(), "2-1", UsbKind::kSerial), "/dev/ttyACM1");
  EXPECT_EQ(usb_device_node(sysfs.string(), "9-9", UsbKind::kSerial), "");
}

}  // namespace
}  // namespace aumer::hal

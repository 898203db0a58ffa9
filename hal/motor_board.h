// The motor board as the rest of aumer sees it (ros2_control's lifecycle, ArduPilot's backends): a small
// public API over interchangeable backends — the serial link to a real board or to `aumer-firmware`'s pty,
// and an in-process board that runs the same firmware code against the simulated drive train.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "firmware/protocol.h"

namespace aumer::hal {

// One telemetry sample (S, P and V frames of one period), stamped when its V frame arrived.
struct MotorTelemetry {
  std::uint64_t stamp_us = 0;
  std::int16_t left_speed_mradps = 0, right_speed_mradps = 0;
  std::int32_t left_counts = 0, right_counts = 0;
  std::uint16_t battery_mv = 0;
  char battery_state = '?';  // F H L E
};

enum class LinkState { kClosed, kWaiting, kUp, kSilent };
const char* to_string(LinkState state);

struct LinkStats {
  std::uint32_t frames_received = 0;
  // Of those, <S…> frames: of the host's own form, so alone they may be its commands echoed back.
  std::uint32_t frames_speed = 0;
  // Frames only the host sends (<K…>, <W…>, <E…>, …) that came back: an echo, not noise (not in
  // frames_malformed; review: an echoing line was also reported as noise on the line every 5 s).
  std::uint32_t frames_echoed = 0;
  std::uint32_t frames_malformed = 0;  // bytes from the board that did not make a valid frame
  // Of those, frames well formed but without a check while check mode is on: a board that does not check.
  std::uint32_t frames_unchecked = 0;
  std::uint32_t rejections = 0;  // <N…> answers from the board
  // Of those, speed references refused because the drivers are not enabled (<NS5>): expected while the host
  // has them disabled, a fault (the board's battery empty, or it was reset) while it has them enabled.
  std::uint32_t speed_refused_not_enabled = 0;
  char last_rejected_id = 0;
  // The board answered <W> with "unknown" (<NW2>): it has no command watchdog (the extension), so nothing
  // stops it but a zero <S> or <E0>.
  bool watchdog_unknown = false;
  protocol::Reject last_rejection = protocol::Reject::kNone;
  // The last refusal other than <NS5>: the one to name when the <NS5>s are expected (review: an unexpected
  // refusal followed by expected ones was labelled <S>).
  char last_other_rejected_id = 0;
  protocol::Reject last_other_rejection = protocol::Reject::kNone;
};

class MotorBoard {
 public:
  virtual ~MotorBoard() = default;
  // Opens the link; false with a reason when it cannot.
  virtual bool open(std::string& error) = 0;
  virtual void close() = 0;
  // After a failed open(): keep trying the device (every second, from poll), as after an unplug, so a board
  // plugged in later is taken up without a restart. Backends with nothing to wait for ignore it.
  virtual void retry_later() {}
  // Moves bytes both ways and parses telemetry; call every control step with the present time.
  virtual void poll(std::uint64_t now_us) = 0;

  virtual void send_speed(std::int16_t left_mradps, std::int16_t right_mradps) = 0;
  virtual void send_gains(std::uint8_t kc, std::uint8_t ki) = 0;
  virtual void send_enable(bool on) = 0;
  virtual void send_watchdog(std::uint16_t ms) = 0;
  virtual void send_check_mode(bool on) = 0;
  virtual void send_identify() = 0;

  virtual std::optional<MotorTelemetry> latest() const = 0;
  // kSilent when no telemetry arrived within `silence_us` (a broken cable, a dead board).
  virtual LinkState link_state(std::uint64_t now_us) const = 0;
  virtual const LinkStats& stats() const = 0;
  // Bytes written to the line since the board was made, every frame of every kind: the host paces its speed
  // commands to what the line carries (Engine::send_speed_paced).
  virtual std::uint64_t bytes_sent() const = 0;
  // Why the device is closed while it is wanted ("/dev/ttyUSB0 went away (Input/output error)"), empty while
  // it is open or was never opened: a device that vanished is not a board that keeps silent.
  virtual std::string device_fault() const { return {}; }
  virtual std::optional<std::uint8_t> identified_version() const = 0;
};

// Serial backend: termios 8N1 raw on a device path (/dev/ttyUSB0, or the pty link of aumer-firmware).
std::unique_ptr<MotorBoard> make_serial_motor_board(const std::string& device,
                                                    unsigned baud = protocol::kDefaultBaud);

}  // namespace aumer::hal

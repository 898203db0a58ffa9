// The host side of the protocol shared by every motor-board backend: encodes commands (with checks when CRC
// mode is on) and assembles telemetry samples from received bytes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "firmware/protocol.h"
#include "hal/motor_board.h"

namespace aumer::hal {

class ProtocolLink {
 public:
  void set_check_mode(bool on);
  bool check_mode() const { return check_mode_; }
  std::string speed(std::int16_t left, std::int16_t right) const;
  std::string gains(std::uint8_t kc, std::uint8_t ki) const;
  std::string flag(char id, bool on) const;
  std::string u16(char id, std::uint16_t value) const;
  std::string check_mode_frame(bool on) const;  // <K…>, always checked
  std::string identify() const;

  // Feeds received bytes; completes a telemetry sample on each V frame.
  void receive(const char* data, std::size_t length, std::uint64_t now_us);

  const std::optional<MotorTelemetry>& latest() const { return latest_; }
  std::uint64_t last_frame_us() const { return last_frame_us_; }
  const LinkStats& stats() const { return stats_; }
  std::optional<std::uint8_t> version() const { return version_; }

 private:
  bool check_mode_ = false;
  protocol::FrameParser parser_{protocol::Direction::kBoardToHost};
  MotorTelemetry pending_;
  std::optional<MotorTelemetry> latest_;
  std::uint64_t last_frame_us_ = 0;
  LinkStats stats_;
  std::optional<std::uint8_t> version_;
  bool frame_has_check_ = false;  // the frame being received has carried a '*' (its check's start)
};

}  // namespace aumer::hal

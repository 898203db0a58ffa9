// Host side of the motor-board protocol; see protocol_link.h.
#include "hal/protocol_link.h"

namespace aumer::hal {

const char* to_string(LinkState state) {
  switch (state) {
    case LinkState::kClosed:
      return "closed";
    case LinkState::kWaiting:
      return "waiting";
    case LinkState::kUp:
      return "up";
    case LinkState::kSilent:
      return "silent";
  }
  return "?";
}

void ProtocolLink::set_check_mode(bool on) {
  check_mode_ = on;
  parser_.require_check(on);
}

std::string ProtocolLink::speed(std::int16_t left, std::int16_t right) const {
  char out[protocol::kMaxFrameBytes];
  return {out, protocol::encode_speed(out, left, right, check_mode_)};
}
std::string ProtocolLink::gains(std::uint8_t kc, std::uint8_t ki) const {
  char out[protocol::kMaxFrameBytes];
  return {out, protocol::encode_gains(out, kc, ki, check_mode_)};
}
std::string ProtocolLink::flag(char id, bool on) const {
  char out[protocol::kMaxFrameBytes];
  return {out, protocol::encode_flag(out, id, on, check_mode_)};
}
std::string ProtocolLink::check_mode_frame(bool on) const {
  // Always checked: a checked frame is valid in both modes, so a board left in check mode by an earlier
  // session takes <K0> too (tryout: an unchecked <K0> was refused with <NK4> and every command after it).
  char out[protocol::kMaxFrameBytes];
  return {out, protocol::encode_flag(out, 'K', on, true)};
}
std::string ProtocolLink::u16(char id, std::uint16_t value) const {
  char out[protocol::kMaxFrameBytes];
  return {out, protocol::encode_u16(out, id, value, check_mode_)};
}
std::string ProtocolLink::identify() const {
  char out[protocol::kMaxFrameBytes];
  return {out, protocol::encode_frame(out, 'Q', nullptr, 0, check_mode_)};
}

void ProtocolLink::receive(const char* data, std::size_t length, std::uint64_t now_us) {
  for (std::size_t i = 0; i < length; ++i) {
    if (data[i] == '<') frame_has_check_ = false;
    if (data[i] == '*') frame_has_check_ = true;
    const protocol::ParseEvent event = parser_.feed(data[i]);
    if (event.kind == protocol::ParseEvent::Kind::kRejected) {
      if (event.reason == protocol::Reject::kUnknown && event.id != '?' &&
          protocol::payload_length(event.id, protocol::Direction::kHostToBoard) >= 0) {
        ++stats_.frames_echoed;  // a command of the host's: no board sends one
        continue;
      }
      ++stats_.frames_malformed;
      // A well-formed frame without a check, in check mode: a board that does not check (no CRC extension).
      if (event.reason == protocol::Reject::kCheckFailed && !frame_has_check_) ++stats_.frames_unchecked;
      continue;
    }
    if (event.kind != protocol::ParseEvent::Kind::kFrame) continue;
    const protocol::Frame& f = parser_.frame();
    ++stats_.frames_received;
    // An <S…> alone says nothing of a board: the host's own speed frames have the same form, so a line that
    // echoes what it is sent (a loopback, a device that echoes) read back as a board that answered (operator
    // tryout: "board up" and Start accepted with no telemetry at all). Only what the host never sends is
    // the board's: <P>, <V>, <I>, <N>.
    if (f.id != 'S') {
      last_frame_us_ = now_us;
    } else {
      ++stats_.frames_speed;
    }
    switch (f.id) {
      case 'S':
        pending_.left_speed_mradps = f.s16(0);
        pending_.right_speed_mradps = f.s16(4);
        break;
      case 'P':
        pending_.left_counts = f.s32(0);
        pending_.right_counts = f.s32(8);
        break;
      case 'V':
        pending_.battery_mv = static_cast<std::uint16_t>(f.hex(0, 4));
        pending_.battery_state = f.payload[4];
        pending_.stamp_us = now_us;
        latest_ = pending_;
        break;
      case 'I':
        version_ = static_cast<std::uint8_t>(f.hex(0, 2));
        break;
      case 'N':
        ++stats_.rejections;
        stats_.last_rejected_id = f.payload[0];
        stats_.last_rejection = static_cast<protocol::Reject>(protocol::hex_value(f.payload[1]));
        if (f.payload[0] == 'W' && stats_.last_rejection == protocol::Reject::kUnknown)
          stats_.watchdog_unknown = true;
        if (f.payload[0] == 'S' && stats_.last_rejection == protocol::Reject::kNotEnabled) {
          ++stats_.speed_refused_not_enabled;
        } else {
          stats_.last_other_rejected_id = stats_.last_rejected_id;
          stats_.last_other_rejection = stats_.last_rejection;
        }
        break;
      default:
        break;
    }
  }
}

}  // namespace aumer::hal

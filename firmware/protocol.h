// The motor-board serial protocol, version 1 (../shared/PROTOCOL.md): the one definition both the firmware
// and hal/ use. Header-only, no heap, no exceptions, no standard library beyond <cstdint>/<cstddef>, so it
// builds for the host and for a Cortex-M alike.
#pragma once

#include <cstddef>
#include <cstdint>

namespace aumer::protocol {

inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::uint8_t kFeatureWatchdog = 1 << 0;
inline constexpr std::uint8_t kFeatureCrc = 1 << 1;

inline constexpr std::uint32_t kDefaultBaud = 9600;
// The line rates both ends take (termios' standard ones that a USB serial adapter and the MCU's UART carry):
// the config's motor_board.baud and aumer-firmware --baud.
inline constexpr unsigned kStandardBauds[] = {1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400};
constexpr bool is_standard_baud(long baud) {
  for (unsigned rate : kStandardBauds)
    if (long(rate) == baud) return true;
  return false;
}
inline constexpr std::uint16_t kDefaultWatchdogMs = 500, kMinWatchdogMs = 50, kMaxWatchdogMs = 5000;
inline constexpr std::uint16_t kDefaultTelemetryMs = 66, kMinTelemetryMs = 10, kMaxTelemetryMs = 1000;
// Largest wheel speed reference accepted: the gearmotor's unloaded nominal speed, 3.16 rad/s (Table 4.3).
inline constexpr std::int16_t kMaxSpeedRefMradps = 3160;
inline constexpr std::int32_t kCountsPerWheelRev = 512 * 655 / 10;  // 512 per motor rev × 65.5 = 33 536

// Reasons of a rejected frame, `<N` X C `>`.
enum class Reject : std::uint8_t {
  kNone = 0,
  kMalformed = 1,
  kUnknown = 2,
  kOutOfRange = 3,
  kCheckFailed = 4,
  kNotEnabled = 5
};

enum class Direction : std::uint8_t { kHostToBoard, kBoardToHost };

// Payload length (characters between the identifier and `>` or `*`) of each frame, −1 if unknown.
constexpr int payload_length(char id, Direction direction) {
  if (direction == Direction::kHostToBoard) {
    switch (id) {
      case 'S':
        return 8;
      case 'G':
        return 4;
      case 'E':
        return 1;
      case 'W':
        return 4;
      case 'R':
        return 4;
      case 'K':
        return 1;
      case 'Q':
        return 0;
      default:
        return -1;
    }
  }
  switch (id) {
    case 'S':
      return 8;
    case 'P':
      return 16;
    case 'V':
      return 5;  // 4 hex digits and a state letter
    case 'I':
      return 4;
    case 'N':
      return 2;  // identifier (or '?') and a reason digit
    default:
      return -1;
  }
}

// Bytes one frame takes on the line: `<`, identifier, payload, the optional `*XX` check, `>`.
constexpr int frame_bytes(char id, Direction direction, bool with_check) {
  return 2 + payload_length(id, direction) + (with_check ? 3 : 0) + 1;
}
// One telemetry set, the S, P and V frames the board sends every telemetry period.
constexpr int telemetry_set_bytes(bool with_check) {
  return frame_bytes('S', Direction::kBoardToHost, with_check) +
         frame_bytes('P', Direction::kBoardToHost, with_check) +
         frame_bytes('V', Direction::kBoardToHost, with_check);
}
inline constexpr std::uint32_t kBitsPerByte = 10;  // 8N1: start bit, 8 data bits, stop bit
// Shortest telemetry period, ms, the line can carry at `baud`: one set's bits, rounded up, and never below
// the protocol's own minimum. The board refuses a shorter `<R>` with `<NR3>`.
constexpr std::uint32_t min_telemetry_ms(std::uint32_t baud, bool with_check) {
  const std::uint32_t line_ms =
      (static_cast<std::uint32_t>(telemetry_set_bytes(with_check)) * kBitsPerByte * 1000 + baud - 1) / baud;
  return line_ms > kMinTelemetryMs ? line_ms : kMinTelemetryMs;
}
static_assert(telemetry_set_bytes(false) == 38 && telemetry_set_bytes(true) == 47);
static_assert(min_telemetry_ms(kDefaultBaud, false) == 40 && min_telemetry_ms(kDefaultBaud, true) == 49);
static_assert(kDefaultTelemetryMs >= min_telemetry_ms(kDefaultBaud, true),
              "the default period fits the line");

// CRC-8, polynomial 0x07, initial value 0, no reflection, no final XOR (CRC-8/SMBUS).
constexpr std::uint8_t crc8(const char* data, std::size_t length) {
  std::uint8_t crc = 0;
  for (std::size_t i = 0; i < length; ++i) {
    crc ^= static_cast<std::uint8_t>(data[i]);
    for (int bit = 0; bit < 8; ++bit)
      crc = static_cast<std::uint8_t>((crc & 0x80) ? (crc << 1) ^ 0x07 : crc << 1);
  }
  return crc;
}

constexpr int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}
inline constexpr char kHexDigits[] = "0123456789ABCDEF";

// Reads `digits` hex digits as an unsigned value; false on a non-hex digit.
constexpr bool parse_hex(const char* text, int digits, std::uint32_t& value) {
  value = 0;
  for (int i = 0; i < digits; ++i) {
    const int v = hex_value(text[i]);
    if (v < 0) return false;
    value = (value << 4) | static_cast<std::uint32_t>(v);
  }
  return true;
}
constexpr void write_hex(char* out, int digits, std::uint32_t value) {
  for (int i = digits - 1; i >= 0; --i) {
    out[i] = kHexDigits[value & 0xF];
    value >>= 4;
  }
}

// A complete, well-formed frame (identifier and payload), as the parser delivers it.
struct Frame {
  static constexpr int kMaxPayload = 16;
  char id = 0;
  char payload[kMaxPayload + 1] = {};
  std::uint8_t length = 0;
  bool checked = false;  // carried a valid `*XX` check

  std::uint32_t hex(int offset, int digits) const {
    std::uint32_t v = 0;
    parse_hex(payload + offset, digits, v);
    return v;
  }
  std::int16_t s16(int offset) const {
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(hex(offset, 4)));
  }
  std::int32_t s32(int offset) const { return static_cast<std::int32_t>(hex(offset, 8)); }
};

// What feeding one byte produced.
struct ParseEvent {
  enum class Kind : std::uint8_t { kNothing, kFrame, kRejected } kind = Kind::kNothing;
  Reject reason = Reject::kNone;
  char id = '?';  // the rejected frame's identifier, '?' if unreadable
};

// Byte-at-a-time frame parser with resynchronisation: bytes outside a frame are ignored, `<` always starts a
// new frame, an overlong frame is rejected and the parser waits for the next `<`.
class FrameParser {
 public:
  explicit FrameParser(Direction incoming) : direction_(incoming) {}

  // After `<K1>` (board) or when the board checks its frames (host): only checked frames are accepted.
  void require_check(bool required) { require_check_ = required; }
  bool check_required() const { return require_check_; }
  const Frame& frame() const { return frame_; }
  std::uint32_t discarded_partials() const { return discarded_partials_; }

  // The UART flagged the next byte (framing, parity, break, overrun): the frame it falls in is rejected as
  // malformed whatever the byte reads as (a garbled byte can still be a hex digit, and unchecked frames have
  // no CRC to catch it); outside a frame it is nothing.
  ParseEvent line_error() {
    if (state_ == State::kIdle) return {};
    return reject(state_ == State::kId ? '?' : frame_.id, Reject::kMalformed);
  }

  ParseEvent feed(char c) {
    if (c == '<') {
      if (state_ != State::kIdle) ++discarded_partials_;
      state_ = State::kId;
      count_ = 0;
      return {};
    }
    switch (state_) {
      case State::kIdle:
        return {};
      case State::kId:
        if (c == '>') return reject('?', Reject::kMalformed);
        frame_.id = c;
        frame_.length = 0;
        frame_.checked = false;
        buffer_[0] = c;
        count_ = 1;
        state_ = State::kPayload;
        return {};
      case State::kPayload:
        if (c == '>') return finish();
        if (c == '*') {
          state_ = State::kCheck;
          check_digits_ = 0;
          return {};
        }
        if (frame_.length >= Frame::kMaxPayload) return reject(frame_.id, Reject::kMalformed);
        frame_.payload[frame_.length++] = c;
        buffer_[count_++] = c;
        return {};
      case State::kCheck:
        if (c == '>') {
          if (check_digits_ != 2) return reject(frame_.id, Reject::kMalformed);
          if (crc8(buffer_, count_) != check_value_) return reject(frame_.id, Reject::kCheckFailed);
          frame_.checked = true;
          return finish();
        }
        if (check_digits_ >= 2 || hex_value(c) < 0) return reject(frame_.id, Reject::kMalformed);
        check_value_ =
            static_cast<std::uint8_t>(check_digits_ == 0 ? hex_value(c) << 4 : check_value_ | hex_value(c));
        ++check_digits_;
        return {};
    }
    return {};
  }

 private:
  enum class State : std::uint8_t { kIdle, kId, kPayload, kCheck };

  ParseEvent reject(char id, Reject reason) {
    state_ = State::kIdle;
    const bool readable = (id >= 'A' && id <= 'Z') || (id >= 'a' && id <= 'z');
    return {ParseEvent::Kind::kRejected, reason, readable ? id : '?'};
  }

  ParseEvent finish() {
    state_ = State::kIdle;
    frame_.payload[frame_.length] = 0;
    const int expected = payload_length(frame_.id, direction_);
    if (expected < 0) return reject(frame_.id, Reject::kUnknown);
    if (frame_.length != expected) return reject(frame_.id, Reject::kMalformed);
    // Every payload character is hex, except the state letter of V and the identifier of N.
    for (int i = 0; i < frame_.length; ++i) {
      const bool letter_slot = (direction_ == Direction::kBoardToHost) &&
                               ((frame_.id == 'V' && i == 4) || (frame_.id == 'N' && i == 0));
      if (!letter_slot && hex_value(frame_.payload[i]) < 0) return reject(frame_.id, Reject::kMalformed);
    }
    // The letter slots hold only what PROTOCOL.md allows (found by tools/fuzz: `<V3070Q>` was accepted).
    if (direction_ == Direction::kBoardToHost && frame_.id == 'V') {
      const char state = frame_.payload[4];
      if (state != 'F' && state != 'H' && state != 'L' && state != 'E')
        return reject('V', Reject::kMalformed);
    }
    if (direction_ == Direction::kBoardToHost && frame_.id == 'N') {
      const char id = frame_.payload[0];
      if (!((id >= 'A' && id <= 'Z') || (id >= 'a' && id <= 'z') || id == '?'))
        return reject('N', Reject::kMalformed);
    }
    if (require_check_ && !frame_.checked) return reject(frame_.id, Reject::kCheckFailed);
    return {ParseEvent::Kind::kFrame, Reject::kNone, frame_.id};
  }

  Direction direction_;
  State state_ = State::kIdle;
  Frame frame_;
  char buffer_[2 + Frame::kMaxPayload] = {};  // identifier and payload: what the CRC covers
  int count_ = 0;
  int check_digits_ = 0;
  std::uint8_t check_value_ = 0;
  bool require_check_ = false;
  std::uint32_t discarded_partials_ = 0;
};

// Frame writer: `<`, identifier, payload, optional `*XX`, `>`. Returns the length written (≤ 24).
inline constexpr std::size_t kMaxFrameBytes = 2 + Frame::kMaxPayload + 3 + 1;

inline std::size_t encode_frame(char* out, char id, const char* payload, std::size_t length,
                                bool with_check) {
  std::size_t n = 0;
  out[n++] = '<';
  out[n++] = id;
  for (std::size_t i = 0; i < length; ++i)
    out[n++] = payload[i];
  if (with_check) {
    const std::uint8_t crc = crc8(out + 1, n - 1);
    out[n++] = '*';
    out[n++] = kHexDigits[crc >> 4];
    out[n++] = kHexDigits[crc & 0xF];
  }
  out[n++] = '>';
  return n;
}

inline std::size_t encode_two_s16(char* out, char id, std::int16_t a, std::int16_t b, bool with_check) {
  char payload[8];
  write_hex(payload, 4, static_cast<std::uint16_t>(a));
  write_hex(payload + 4, 4, static_cast<std::uint16_t>(b));
  return encode_frame(out, id, payload, 8, with_check);
}
inline std::size_t encode_speed(char* out, std::int16_t left_mradps, std::int16_t right_mradps,
                                bool with_check) {
  return encode_two_s16(out, 'S', left_mradps, right_mradps, with_check);
}
inline std::size_t encode_gains(char* out, std::uint8_t kc, std::uint8_t ki, bool with_check) {
  char payload[4];
  write_hex(payload, 2, kc);
  write_hex(payload + 2, 2, ki);
  return encode_frame(out, 'G', payload, 4, with_check);
}
inline std::size_t encode_flag(char* out, char id, bool on, bool with_check) {
  const char payload[1] = {on ? '1' : '0'};
  return encode_frame(out, id, payload, 1, with_check);
}
inline std::size_t encode_u16(char* out, char id, std::uint16_t value, bool with_check) {
  char payload[4];
  write_hex(payload, 4, value);
  return encode_frame(out, id, payload, 4, with_check);
}
inline std::size_t encode_positions(char* out, std::int32_t left_counts, std::int32_t right_counts,
                                    bool with_check) {
  char payload[16];
  write_hex(payload, 8, static_cast<std::uint32_t>(left_counts));
  write_hex(payload + 8, 8, static_cast<std::uint32_t>(right_counts));
  return encode_frame(out, 'P', payload, 16, with_check);
}
inline std::size_t encode_battery(char* out, std::uint16_t millivolts, char state, bool with_check) {
  char payload[5];
  write_hex(payload, 4, millivolts);
  payload[4] = state;
  return encode_frame(out, 'V', payload, 5, with_check);
}
inline std::size_t encode_identity(char* out, std::uint8_t version, std::uint8_t features, bool with_check) {
  char payload[4];
  write_hex(payload, 2, version);
  write_hex(payload + 2, 2, features);
  return encode_frame(out, 'I', payload, 4, with_check);
}
inline std::size_t encode_reject(char* out, char id, Reject reason, bool with_check) {
  const char payload[2] = {id, kHexDigits[static_cast<std::uint8_t>(reason) & 0xF]};
  return encode_frame(out, 'N', payload, 2, with_check);
}

}  // namespace aumer::protocol

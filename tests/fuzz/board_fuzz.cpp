// libFuzzer target: the firmware's side of the protocol (firmware/board) fed arbitrary bytes, a millisecond
// apart, with its control and telemetry periods running. Beyond not crashing or hanging, it checks that the
// board acts on nothing but a valid frame: whenever the speed references change to non-zero values, the bytes
// just received must end in a well-formed <S…> frame carrying exactly those values (and a correct CRC-8 when
// check mode is on). Changes to zero may also come from <E0>, the watchdog or the battery.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include "firmware/board.h"
#include "firmware/protocol.h"

namespace {

using namespace aumer;

class NullPort : public firmware::BoardPort {
 public:
  std::int32_t encoder_counts(int) override { return 0; }
  void set_drive(int, std::int16_t) override {}
  void enable_drivers(bool) override {}
  std::uint16_t battery_millivolts() override { return 12400; }
  void uart_write(const char*, std::size_t) override {}
  std::size_t uart_pending() override { return 0; }
};

int hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// The independent oracle: does `tail` end in <S + 8 hex [+ *XX] + > decoding to (left, right)?
bool ends_in_speed_frame(const std::string& tail, bool check_mode, std::int16_t left, std::int16_t right) {
  const std::size_t open = tail.rfind('<');
  if (open == std::string::npos || tail.back() != '>') return false;
  const std::string frame = tail.substr(open + 1, tail.size() - open - 2);  // between < and >
  const bool checked = frame.size() == 12 && frame[9] == '*';
  if (frame.size() != 9 && !checked) return false;
  if (frame[0] != 'S') return false;
  if (check_mode && !checked) return false;
  std::uint32_t value = 0;
  for (int i = 1; i <= 8; ++i) {
    if (hex(frame[i]) < 0) return false;
    value = value << 4 | static_cast<std::uint32_t>(hex(frame[i]));
  }
  if (checked) {
    if (hex(frame[10]) < 0 || hex(frame[11]) < 0) return false;
    const auto crc = static_cast<std::uint8_t>(hex(frame[10]) << 4 | hex(frame[11]));
    if (protocol::crc8(frame.data(), 9) != crc) return false;
  }
  return static_cast<std::int16_t>(value >> 16) == left && static_cast<std::int16_t>(value & 0xFFFF) == right;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  NullPort port;
  const firmware::BoardConfig config;
  firmware::Board board(config, port);
  std::uint64_t now_us = 1000;
  board.service(now_us);
  std::string tail;
  for (std::size_t i = 0; i < size; ++i) {
    const bool check_mode = board.check_mode();
    const std::int16_t before[2] = {board.reference_mradps(0), board.reference_mradps(1)};
    board.receive(static_cast<char>(data[i]), now_us);
    tail.push_back(static_cast<char>(data[i]));
    if (tail.size() > 32) tail.erase(0, tail.size() - 32);
    const std::int16_t after[2] = {board.reference_mradps(0), board.reference_mradps(1)};
    const bool changed = before[0] != after[0] || before[1] != after[1];
    if (changed && (after[0] != 0 || after[1] != 0) &&
        !ends_in_speed_frame(tail, check_mode, after[0], after[1]))
      std::abort();  // a speed applied that no valid frame asked for
    if (after[0] > protocol::kMaxSpeedRefMradps || after[0] < -protocol::kMaxSpeedRefMradps ||
        after[1] > protocol::kMaxSpeedRefMradps || after[1] < -protocol::kMaxSpeedRefMradps)
      std::abort();  // beyond what the board accepts
    now_us += 1000;
    board.service(now_us);
  }
  return 0;
}

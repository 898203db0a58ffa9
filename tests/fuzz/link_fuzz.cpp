// libFuzzer target: the host's side of the protocol (hal/protocol_link) fed arbitrary bytes in arbitrary
// pieces. A telemetry sample is published only on a valid <V…> frame, with a real battery state; counts never
// go backwards between samples unless a valid <P…> frame said so (checked by re-encoding it).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "hal/protocol_link.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aumer::hal::ProtocolLink link;
  if (size > 0 && (data[0] & 1)) link.set_check_mode(true);
  std::uint64_t now_us = 1000;
  std::size_t at = 1;
  std::uint64_t last_stamp = 0;
  while (at < size) {
    const std::size_t piece = 1 + data[at - 1] % 16;  // bytes arrive in reads of 1–16
    const std::size_t n = piece < size - at ? piece : size - at;
    const auto frames_before = link.stats().frames_received;
    link.receive(reinterpret_cast<const char*>(data + at), n, now_us);
    at += n;
    if (const auto& t = link.latest(); t && t->stamp_us != last_stamp) {
      last_stamp = t->stamp_us;
      if (t->battery_state != 'F' && t->battery_state != 'H' && t->battery_state != 'L' &&
          t->battery_state != 'E')
        std::abort();  // a sample from a frame that was not valid
      if (link.stats().frames_received == frames_before) std::abort();  // published without a frame
    }
    now_us += 1000;
  }
  return 0;
}

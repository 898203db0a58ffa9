// Sets a terminal's speed the way some serial libraries do for every rate: the kernel's termios2 with BOTHER
// and the rate as a number (tests only; apart, as <asm/termbits.h> clashes with <termios.h>).
#pragma once

namespace aumer::test {

// Both directions at `bps`, the rest of the terminal's settings kept; false when the ioctl fails.
bool set_speed_through_bother(int fd, long bps);

}  // namespace aumer::test

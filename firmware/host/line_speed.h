// A terminal's output speed in bits per second, as the kernel holds it: the standard rates a client sets with
// tcsetattr (B9600) and any rate set through termios2 with BOTHER (as some serial libraries set every rate)
// alike. glibc's cfgetospeed() reads the latter as BOTHER, not as its rate (review: a client at exactly 9600
// through BOTHER was taken for another baud, and garbled). Linux (host) only.
#pragma once

namespace aumer::firmware {

// -1 when the speed cannot be read (not a terminal); 0 for B0 (hang up).
long line_output_speed_bps(int fd);

}  // namespace aumer::firmware

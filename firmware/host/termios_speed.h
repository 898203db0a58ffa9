// The termios speed of each of the protocol's standard line rates (protocol::kStandardBauds): the serial
// backend sets it on the port, and the host firmware on its pty, reading back a client's to tell a wrong
// rate. Host (POSIX) only.
#pragma once

#include <termios.h>

namespace aumer::firmware {

// B0 for a rate that is not one of the standard ones.
inline speed_t termios_speed(long baud) {
  switch (baud) {
    case 1200:
      return B1200;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    default:
      return B0;
  }
}

}  // namespace aumer::firmware

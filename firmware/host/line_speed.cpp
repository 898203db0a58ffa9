// The kernel's own termios2 (TCGETS2): apart from the other host files, as <asm/termbits.h> and glibc's
// <termios.h> define the same names.
#include "firmware/host/line_speed.h"

#include <asm/termbits.h>
#include <sys/ioctl.h>

namespace aumer::firmware {

long line_output_speed_bps(int fd) {
  struct termios2 tio {};
  if (ioctl(fd, TCGETS2, &tio) != 0) return -1;
  return static_cast<long>(tio.c_ospeed);
}

}  // namespace aumer::firmware

#include "tests/termios2_support.h"

#include <asm/termbits.h>
#include <sys/ioctl.h>

namespace aumer::test {

bool set_speed_through_bother(int fd, long bps) {
  struct termios2 tio {};
  if (ioctl(fd, TCGETS2, &tio) != 0) return false;
  tio.c_cflag &= ~CBAUD;
  tio.c_cflag |= BOTHER;
  tio.c_cflag &= ~(CBAUD << IBSHIFT);
  tio.c_cflag |= BOTHER << IBSHIFT;
  tio.c_ispeed = tio.c_ospeed = static_cast<speed_t>(bps);
  return ioctl(fd, TCSETS2, &tio) == 0;
}

}  // namespace aumer::test

// `aumer-firmware --pty LINK [--baud N] [--realtime]`: the motor-board firmware built for the host, running
// against the simulated drive train and speaking PROTOCOL.md on a pseudo-terminal (CONVENTIONS.md), like
// Zephyr's native_sim. The loop ticks every millisecond of wall-clock time; bytes move at the baud rate.
#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>

#include "firmware/board.h"
#include "firmware/host/sim_port.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

int usage(const char* message) {
  std::fprintf(stderr, "aumer-firmware: %s (usage: aumer-firmware --pty LINK [--baud N] [--realtime])\n",
               message);
  return 2;
}

std::uint64_t monotonic_us() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::uint64_t(ts.tv_sec) * 1000000u + std::uint64_t(ts.tv_nsec) / 1000u;
}

}  // namespace

int main(int argc, char** argv) {
  std::string link;
  long baud = aumer::protocol::kDefaultBaud;
  bool realtime = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::printf(
          "aumer-firmware --pty LINK [--baud N] [--realtime]\n"
          "  The AUMER motor-board firmware on the host: the real firmware code against the simulated drive\n"
          "  train of thesis ch. 4, speaking PROTOCOL.md on a pseudo-terminal. LINK becomes a symbolic link "
          "to\n"
          "  the pty's device. --baud paces the bytes (default 9600, 8N1). --realtime asks for SCHED_FIFO "
          "and\n"
          "  locked memory (needs the privilege). SIGTERM/SIGINT exit 0 and remove LINK.\n");
      return 0;
    } else if (arg == "--pty" && i + 1 < argc) {
      link = argv[++i];
    } else if (arg == "--baud" && i + 1 < argc) {
      char* end = nullptr;
      baud = std::strtol(argv[++i], &end, 10);
      if (!end || *end || baud < 300 || baud > 4000000)
        return usage("--baud must be a number from 300 to 4000000");
    } else if (arg == "--realtime") {
      realtime = true;
    } else {
      return usage(("unknown argument '" + arg + "'").c_str());
    }
  }
  if (link.empty()) return usage("--pty LINK is required");

  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
    std::fprintf(stderr, "aumer-firmware: cannot create a pseudo-terminal: %s\n", std::strerror(errno));
    return 1;
  }
  const char* slave_name = ptsname(master);
  // Hold the slave open in raw mode: no echo or line editing may turn telemetry into input, and the pty stays
  // up while clients come and go.
  const int slave = open(slave_name, O_RDWR | O_NOCTTY);
  termios tio{};
  if (slave < 0 || tcgetattr(slave, &tio) != 0) {
    std::fprintf(stderr, "aumer-firmware: cannot open %s: %s\n", slave_name, std::strerror(errno));
    return 1;
  }
  cfmakeraw(&tio);
  tcsetattr(slave, TCSANOW, &tio);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  // Replace a stale link from an earlier run, but never a regular file someone left there.
  struct stat existing {};
  if (lstat(link.c_str(), &existing) == 0) {
    if (!S_ISLNK(existing.st_mode)) {
      std::fprintf(stderr, "aumer-firmware: %s exists and is not a symbolic link\n", link.c_str());
      return 1;
    }
    unlink(link.c_str());
  }
  if (symlink(slave_name, link.c_str()) != 0) {
    std::fprintf(stderr, "aumer-firmware: cannot create the link %s: %s\n", link.c_str(),
                 std::strerror(errno));
    return 1;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  if (realtime) {
    sched_param param{};
    param.sched_priority = 50;
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0 || mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
      std::fprintf(stderr, "aumer-firmware: --realtime: %s; running with normal scheduling\n",
                   std::strerror(errno));
  }
  std::fprintf(stderr, "aumer-firmware: %s -> %s, %ld baud 8N1\n", link.c_str(), slave_name, baud);

  aumer::firmware::SimulatedDriveTrainPort port;
  const aumer::firmware::BoardConfig config;
  aumer::firmware::Board board(config, port);
  // 8N1: ten bit times per byte.
  const double bytes_per_us = baud / 10.0 / 1e6;
  double rx_credit = 0, tx_credit = 0;
  std::uint64_t now = monotonic_us(), last = now;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (!g_stop) {
    now = monotonic_us();
    const double elapsed_us = double(now - last);
    last = now;
    // A byte takes its bit times on the line: credit accrues with time, capped at a few bytes of burst.
    rx_credit = std::min(rx_credit + elapsed_us * bytes_per_us, 64.0);
    tx_credit = std::min(tx_credit + elapsed_us * bytes_per_us, 64.0);
    while (rx_credit >= 1.0) {
      char byte;
      const ssize_t n = read(master, &byte, 1);
      if (n != 1) break;
      rx_credit -= 1.0;
      board.receive(byte, now);
    }
    board.service(now);
    port.step_physics(elapsed_us * 1e-6);
    if (tx_credit >= 1.0 && port.transmit_pending() > 0) {
      const std::string out = port.take_transmit(static_cast<std::size_t>(tx_credit));
      const ssize_t written = write(master, out.data(), out.size());
      if (written > 0) tx_credit -= double(written);
    }
    next.tv_nsec += 1000000;
    if (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  unlink(link.c_str());
  close(slave);
  close(master);
  std::fprintf(stderr, "aumer-firmware: stopped\n");
  return 0;
}

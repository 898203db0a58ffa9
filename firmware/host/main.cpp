// `aumer-firmware --pty LINK [--baud N] [--realtime]`: the motor-board firmware built for the host, running
// against the simulated drive train and speaking PROTOCOL.md on a pseudo-terminal (CONVENTIONS.md), like
// Zephyr's native_sim. The loop ticks every millisecond of wall-clock time; bytes move at the baud rate.
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "firmware/host/pty_firmware.h"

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

}  // namespace

int main(int argc, char** argv) {
  std::string link;
  long baud = aumer::protocol::kDefaultBaud;
  bool realtime = false, baud_given = false;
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
          "  locked memory (needs the privilege). SIGTERM/SIGINT/SIGHUP exit 0 and remove LINK.\n");
      return 0;
    } else if ((arg == "--pty" || arg == "--baud") && i + 1 >= argc) {
      return usage((arg + " needs a value").c_str());
    } else if ((arg == "--pty" && !link.empty()) || (arg == "--baud" && baud_given)) {
      return usage((arg + " is given twice").c_str());  // as aumer refuses a duplicated option
    } else if (arg == "--pty") {
      link = argv[++i];
      if (link.empty()) return usage("--pty needs a value");
    } else if (arg == "--baud") {
      baud_given = true;
      char* end = nullptr;
      baud = std::strtol(argv[++i], &end, 10);
      // The rates motor_board.baud takes (review: any rate from 300 was taken, and at 300 baud no telemetry
      // period fits the line).
      if (!end || *end || !aumer::protocol::is_standard_baud(baud))
        return usage(
            "--baud must be a standard rate: 1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200 or "
            "230400");
    } else if (arg == "--realtime") {
      realtime = true;
    } else {
      return usage(("unknown argument '" + arg + "'").c_str());
    }
  }
  if (link.empty()) return usage("--pty LINK is required");

  aumer::firmware::PtyFirmware firmware(baud);
  std::string error;
  if (!firmware.open(link, error)) {
    std::fprintf(stderr, "aumer-firmware: %s\n", error.c_str());
    return 1;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::signal(SIGHUP, on_signal);  // a closed terminal: stop cleanly and remove LINK, like SIGTERM
  std::signal(SIGPIPE, SIG_IGN);
  if (realtime) {
    sched_param param{};
    param.sched_priority = 50;
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0 || mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
      std::fprintf(stderr, "aumer-firmware: --realtime: %s; running with normal scheduling\n",
                   std::strerror(errno));
  }
  std::fprintf(stderr, "aumer-firmware: %s -> %s, %ld baud 8N1\n", link.c_str(), firmware.device().c_str(),
               baud);
  firmware.run([] { return g_stop != 0; });
  std::fprintf(stderr, "aumer-firmware: stopped\n");
  return 0;
}

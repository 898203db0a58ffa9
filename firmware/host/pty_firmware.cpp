// See pty_firmware.h.
#include "firmware/host/pty_firmware.h"

#include "firmware/host/line_speed.h"
#include "firmware/host/pty_link.h"
#include "firmware/host/termios_speed.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

namespace aumer::firmware {

std::uint64_t monotonic_us() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::uint64_t(ts.tv_sec) * 1000000u + std::uint64_t(ts.tv_nsec) / 1000u;
}

namespace {
// The board knows the line's rate: it bounds the telemetry period it accepts.
BoardConfig line_config(long baud) {
  BoardConfig config;
  config.baud = static_cast<std::uint32_t>(baud);
  return config;
}
}  // namespace

PtyFirmware::PtyFirmware(long baud, const sim::WorldSettings& world)
    : port_(world),
      config_(line_config(baud)),
      board_(config_, port_),
      bytes_per_us_(baud / 10.0 / 1e6),  // 8N1: 10 bits
      baud_(baud) {}

namespace {

// A byte as a UART at another rate than its sender's reads it: never the byte sent, and never a frame's '<'
// (its start bit and a few data bits sampled at the wrong times; here pseudo-random with the top bit set,
// as a slow receiver reads the idle line's 1s into the high bits).
char garbled(char byte, std::uint32_t& state) {
  state = state * 1664525u + 1013904223u + static_cast<unsigned char>(byte);
  return static_cast<char>(0x80 | (state >> 25));
}

// Where the symbolic link `link` points; empty when it is not a readable link.
std::string link_target(const std::string& link) {
  char target[4096];
  const ssize_t n = readlink(link.c_str(), target, sizeof target - 1);
  return n > 0 ? std::string(target, static_cast<std::size_t>(n)) : std::string();
}

}  // namespace

PtyFirmware::~PtyFirmware() {
  // Only a link that still points at our own device: another instance may have taken the name since.
  if (!link_.empty() && link_target(link_) == device_) unlink(link_.c_str());
  if (link_lock_ >= 0) ::close(link_lock_);  // the lock file stays: removing it would race the next one
  if (slave_ >= 0) ::close(slave_);
  if (master_ >= 0) ::close(master_);
}

bool PtyFirmware::open(const std::string& link, std::string& error) {
  master_ = posix_openpt(O_RDWR | O_NOCTTY);
  if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) {
    error = std::string("cannot create a pseudo-terminal: ") + std::strerror(errno);
    return false;
  }
  device_ = ptsname(master_);
  // Hold the slave open in raw mode: no echo or line editing may turn telemetry into input.
  slave_ = ::open(device_.c_str(), O_RDWR | O_NOCTTY);
  termios tio{};
  if (slave_ < 0 || tcgetattr(slave_, &tio) != 0) {
    error = "cannot open " + device_ + ": " + std::strerror(errno);
    return false;
  }
  cfmakeraw(&tio);
  // At this board's rate until a client sets another (a client that never sets one takes the line as it is).
  cfsetispeed(&tio, termios_speed(baud_));
  cfsetospeed(&tio, termios_speed(baud_));
  tcsetattr(slave_, TCSANOW, &tio);
  fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
  if (!link.empty()) {
    // The link's lock first: held, the link is a live instance's, whatever its times say (review: after a
    // chmod of a live instance's pty, a second instance took its link as stale). Retried for a moment, as a
    // console may be testing it (link_held_by_firmware).
    const std::string lock = link_lock_path(link);
    link_lock_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (link_lock_ < 0) {
      error = "cannot create " + lock + ": " + std::strerror(errno);
      return false;
    }
    bool locked = false;
    for (int attempt = 0; attempt < 10 && !(locked = flock(link_lock_, LOCK_EX | LOCK_NB) == 0); ++attempt)
      usleep(20000);
    if (!locked) {
      error = link + " is in use by another aumer-firmware (it holds " + lock +
              "); stop that one or choose another LINK";
      return false;
    }
    struct stat existing {};
    if (lstat(link.c_str(), &existing) == 0) {
      if (!S_ISLNK(existing.st_mode)) {
        error = link + " exists and is not a symbolic link";
        return false;
      }
      // A link to a live device (another aumer-firmware's pty, say) is in use: refuse rather than take
      // it over. A link whose device has gone (its firmware died without removing it) is stale: replace it,
      // as is one to the pty just opened here (integrator tryout: after a kill -9 the kernel gave the new
      // process the dead one's /dev/pts/N, and it refused its own device).
      // A link to a pty made after it is stale too: a killed instance's number handed to another pty, a
      // terminal say (review: the console's advice, start aumer-firmware again on the link, was refused).
      struct stat target {};
      if (stat(link.c_str(), &target) == 0 && S_ISCHR(target.st_mode) && link_target(link) != device_ &&
          stale_pty_link(link, /*check_lock=*/false).empty()) {
        error = link + " is in use: it points at the live device " + link_target(link) +
                " (another aumer-firmware?); stop that one or choose another LINK";
        return false;
      }
      unlink(link.c_str());
    }
    if (symlink(device_.c_str(), link.c_str()) != 0) {
      error = "cannot create the link " + link + ": " + std::strerror(errno);
      return false;
    }
    link_ = link;
  }
  last_us_ = monotonic_us();
  return true;
}

void PtyFirmware::tick(std::uint64_t now_us) {
  const double elapsed_us = now_us > last_us_ ? double(now_us - last_us_) : 0.0;
  last_us_ = std::max(last_us_, now_us);
  // A byte takes its bit times on the line: credit accrues with time, capped at a few bytes of burst.
  rx_credit_ = std::min(rx_credit_ + elapsed_us * bytes_per_us_, 64.0);
  tx_credit_ = std::min(tx_credit_ + elapsed_us * bytes_per_us_, 64.0);
  const bool cut = line_cut_;
  // The time since the last tick first, then the bytes that came in it, stamped now: they are read at its
  // end. The other way round, a stall hid itself from the watchdog (operator tryout: the firmware paused 6 s
  // with a frame queued, and the robot drove on 1.3 m; the frame, stamped at the resume, was fresh all
  // through the gap).
  if (elapsed_us > 0) port_.world().record_gap(elapsed_us * 1e-6);
  for (std::uint64_t t = now_us - static_cast<std::uint64_t>(elapsed_us); t < now_us;) {
    const std::uint64_t next = std::min<std::uint64_t>(now_us, t + 1000);
    board_.service(next);
    port_.step_physics((next - t) * 1e-6);
    t = next;
  }
  // The client's line speed (the slave's termios, which the client's tcsetattr sets), at every tick: checked
  // every 100 ms, a telemetry set went out clean after the host set another rate, and the host heard the
  // board (one ioctl a millisecond).
  // Compared as numbers, from the kernel's termios2: a rate set through BOTHER is its number there.
  if (slave_ >= 0) {
    const long speed_bps = line_output_speed_bps(slave_);
    if (speed_bps >= 0) other_baud_ = speed_bps != baud_ && speed_bps != 0;
  }
  while (!cut && rx_credit_ >= 1.0) {
    char byte;
    if (read(master_, &byte, 1) != 1) break;
    rx_credit_ -= 1.0;
    board_.receive(other_baud_ ? garbled(byte, garble_state_) : byte, now_us);
  }
  if (cut) {
    port_.take_transmit(port_.transmit_pending());  // lost on the cut line
  } else if (tx_credit_ >= 1.0 && port_.transmit_pending() > 0) {
    std::string out = port_.take_transmit(static_cast<std::size_t>(tx_credit_));
    if (other_baud_)
      for (char& byte : out)
        byte = garbled(byte, garble_state_);
    const ssize_t written = write(master_, out.data(), out.size());
    if (written > 0) tx_credit_ -= double(written);
  }
}

void PtyFirmware::run(const std::function<bool()>& stop,
                      const std::function<void(std::uint64_t)>& after_tick) {
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (!stop()) {
    const std::uint64_t now = monotonic_us();
    tick(now);
    if (after_tick) after_tick(now);
    next.tv_nsec += 1000000;
    if (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
}

}  // namespace aumer::firmware

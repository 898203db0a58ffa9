// Serial (termios) motor-board backend; see motor_board.h.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>

#include "firmware/host/pty_link.h"
#include "firmware/host/termios_speed.h"
#include "hal/motor_board.h"
#include "hal/protocol_link.h"

namespace aumer::hal {
namespace {

constexpr std::uint64_t kSilenceUs = 500000;  // ~7 telemetry periods at the default 66 ms

// What a port path is, as far as telling a pseudo-terminal's number given to someone else goes.
struct PortIdentity {
  bool via_link = false;  // the path is a symbolic link (aumer-firmware's --pty LINK)
  ino_t link_inode = 0;
  timespec link_changed{};
  bool pseudo_terminal = false;  // the device is a UNIX 98 pty slave (/dev/pts/N, majors 136-143)
  dev_t device = 0;
  timespec device_changed{};  // set when the kernel creates the pty (and by grantpt's chown)
};

PortIdentity identify(const std::string& path) {
  PortIdentity id;
  struct stat link {};
  struct stat device {};
  // The link that names the device (the last of a chain: a fixed ~/port to a /tmp link that the firmware
  // makes again at each start, review), not the first.
  const std::string named_by = firmware::last_link(path);
  if (!named_by.empty() && lstat(named_by.c_str(), &link) == 0) {
    id.via_link = true;
    id.link_inode = link.st_ino;
    id.link_changed = link.st_ctim;
  }
  if (stat(path.c_str(), &device) == 0 && S_ISCHR(device.st_mode) && firmware::is_pty_slave(device.st_rdev)) {
    id.pseudo_terminal = true;
    id.device = device.st_rdev;
    id.device_changed = device.st_ctim;
  }
  return id;
}

bool same_time(const timespec& a, const timespec& b) {
  return a.tv_sec == b.tv_sec && a.tv_nsec == b.tv_nsec;
}

// Why the lost port `path` (opened as `was`) must not be opened again as it is now, or empty. A pty whose far
// end closed is gone for good, and the kernel hands its number to the next pty opened: a terminal, an SSH
// session (integrator tryout: after kill -KILL of aumer-firmware its link still named /dev/pts/N, and the
// console reopened that path every second, to put it in raw mode and write speed frames into whatever had
// the number). A restarted aumer-firmware replaces its link, even for the same number, so a link that
// changed is followed; a link unchanged, or a pty named by its number, to a pty created since is refused.
std::string reused_pseudo_terminal(const std::string& path, const PortIdentity& was) {
  if (!was.pseudo_terminal) return {};
  const PortIdentity now = identify(path);
  if (!now.pseudo_terminal || now.device != was.device || same_time(now.device_changed, was.device_changed))
    return {};
  char resolved[PATH_MAX];
  const std::string number = realpath(path.c_str(), resolved) ? std::string(resolved) : path;
  if (was.via_link) {
    if (!now.via_link || now.link_inode != was.link_inode || !same_time(now.link_changed, was.link_changed))
      return {};
    return "it still points at " + number +
           ", a new pseudo-terminal that is not the board's: not reopened until aumer-firmware is started "
           "again on " +
           path + " (it replaces the link)";
  }
  return number +
         " is now a new pseudo-terminal, not the board's: not reopened (name aumer-firmware's "
         "--pty LINK as the port to reconnect after a restart)";
}

// Why the link `path` must not be opened, or empty: it names a pty made after the link (firmware::
// stale_pty_link). A console started after a kill -KILL of aumer-firmware would open whatever had the number.
std::string stale_link(const std::string& path) {
  const std::string why = firmware::stale_pty_link(path);
  return why.empty() ? why
                     : why + "; not opened (start aumer-firmware again with --pty " + path +
                           ": it replaces such a link)";
}

// Whether `fd` is this process's own terminal: /dev/tty (whichever terminal the process has), its controlling
// terminal by any name (review: /dev/pts/N with the output redirected, `… >log 2>&1 </dev/null &`, was
// taken), the device its standard input, output or error is, or the system console (/dev/tty0, the
// foreground virtual terminal, and /dev/console: never a motor board's line).
bool is_own_terminal(int fd) {
  struct stat port {};
  if (::fstat(fd, &port) != 0 || !S_ISCHR(port.st_mode)) return false;
  if (port.st_rdev == makedev(5, 0) || port.st_rdev == makedev(5, 1) || port.st_rdev == makedev(4, 0))
    return true;
  if (::tcgetsid(fd) != -1) return true;  // the kernel answers only for the caller's controlling terminal
  for (const int standard : {STDIN_FILENO, STDOUT_FILENO, STDERR_FILENO}) {
    struct stat s {};
    if (::isatty(standard) && ::fstat(standard, &s) == 0 && S_ISCHR(s.st_mode) && s.st_rdev == port.st_rdev)
      return true;
  }
  return false;
}

class SerialMotorBoard final : public MotorBoard {
 public:
  SerialMotorBoard(std::string device, unsigned baud) : device_(std::move(device)), baud_(baud) {}
  ~SerialMotorBoard() override { close(); }

  bool open(std::string& error) override {
    const speed_t speed = firmware::termios_speed(baud_);
    if (speed == 0) {
      error = "unsupported baud rate " + std::to_string(baud_);
      return false;
    }
    if (const std::string stale = stale_link(device_); !stale.empty()) {
      error = stale;
      return false;
    }
    fd_ = ::open(device_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);  // no child inherits the lock
    if (fd_ < 0) {
      error = device_ + ": " + std::strerror(errno);
      return false;
    }
    termios tio{};
    if (tcgetattr(fd_, &tio) != 0) {
      error = device_ + ": not a serial device (" + std::strerror(errno) + ")";
      close();
      return false;
    }
    // The terminal aumer runs in is a terminal too (operator tryout: with port /dev/tty the host's frames
    // went onto the operator's screen, and the shell was left raw at 9600 baud, without echo, after the
    // console).
    if (is_own_terminal(fd_)) {
      error = device_ +
              ": the terminal aumer runs in, not a serial port to the motor board (the board's adapter is "
              "/dev/ttyUSB0, /dev/ttyACM0 or a /dev/serial/by-id/… name; `aumer devices` lists them)";
      close();
      return false;
    }
    // One program on the board at a time (integrator tryout: two consoles on one port both ran "ok", each
    // reading half of the telemetry, and one's odometry moved with the other's driving). An advisory lock, as
    // other serial tools take; it goes with the descriptor.
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      error = errno == EWOULDBLOCK
                  ? device_ +
                        ": in use by another program (another aumer console?); stop it or choose another port"
                  : device_ + ": cannot lock it (" + std::strerror(errno) + ")";
      close();
      return false;
    }
    cfmakeraw(&tio);  // 8 data bits, no parity, no echo, no line editing
    tio.c_cflag &= ~(CSTOPB | CRTSCTS);
    tio.c_cflag |= CLOCAL | CREAD;
    cfsetispeed(&tio, speed);
    cfsetospeed(&tio, speed);
    if (tcsetattr(fd_, TCSANOW, &tio) != 0) {
      error =
          device_ + ": cannot set 8N1 at " + std::to_string(baud_) + " baud (" + std::strerror(errno) + ")";
      close();
      return false;
    }
    tcflush(fd_, TCIOFLUSH);
    identity_ = identify(device_);
    opened_us_ = 0;
    wanted_ = true;
    fault_.clear();
    gone_.clear();
    return true;
  }

  void close() override {
    wanted_ = false;
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    fault_.clear();
    gone_.clear();
  }
  void retry_later() override {
    if (fd_ >= 0) return;
    wanted_ = true;
    last_retry_us_ = 0;
  }

  void poll(std::uint64_t now_us) override {
    if (opened_us_ == 0) opened_us_ = now_us;
    now_us_ = now_us;
    if (fd_ < 0) {
      // Unplugged (or the firmware restarted): try the device again every second, recovering without a
      // restart.
      if (!wanted_ || now_us - last_retry_us_ < 1000000) return;
      last_retry_us_ = now_us;
      std::string error;
      const std::string gone = gone_;  // open() clears it
      if (const std::string reused = reused_pseudo_terminal(device_, identity_); !reused.empty()) {
        fault_ = gone.empty() ? reused : gone + "; " + reused;
        return;
      }
      if (!open(error)) {
        wanted_ = true;
        // Still why it went away, or, for one missing from the start, why it cannot be opened (review: a
        // failed retry left no reason, and a device gone read as a board keeping silent). A device back but
        // refused (in use, no permission) says that too, as what to act on (review); the same text at every
        // retry, not one growing by a clause a second.
        gone_ = gone;
        fault_ = gone.empty()                                             ? error
                 : error.find(std::strerror(ENOENT)) != std::string::npos ? gone
                                                                          : gone + "; reopening: " + error;
        return;
      }
      opened_us_ = now_us;
    }
    char buffer[512];
    for (;;) {
      const ssize_t n = ::read(fd_, buffer, sizeof buffer);
      if (n > 0) {
        link_.receive(buffer, static_cast<std::size_t>(n), now_us);
        continue;
      }
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) break;
      // EOF or EIO: the device went away (unplugged adapter, firmware exited).
      if (n == 0)
        drop("end of file");
      else if (errno == EIO || errno == ENXIO)
        drop(std::strerror(errno));
      break;
    }
  }

  void send_speed(std::int16_t l, std::int16_t r) override { write(link_.speed(l, r)); }
  void send_gains(std::uint8_t kc, std::uint8_t ki) override { write(link_.gains(kc, ki)); }
  void send_enable(bool on) override { write(link_.flag('E', on)); }
  void send_watchdog(std::uint16_t ms) override { write(link_.u16('W', ms)); }
  void send_check_mode(bool on) override {
    write(link_.check_mode_frame(on));
    link_.set_check_mode(on);  // the board answers checked from the next frame on
  }
  void send_identify() override { write(link_.identify()); }

  std::optional<MotorTelemetry> latest() const override { return link_.latest(); }
  LinkState link_state(std::uint64_t now_us) const override {
    if (fd_ < 0) return wanted_ ? LinkState::kSilent : LinkState::kClosed;  // lost, being retried
    const std::uint64_t last = link_.last_frame_us();
    // Asked about a time before the last frame (a request applied between steps): not silent.
    if (last == 0) return now_us > opened_us_ + kSilenceUs ? LinkState::kSilent : LinkState::kWaiting;
    return now_us > last + kSilenceUs ? LinkState::kSilent : LinkState::kUp;
  }
  const LinkStats& stats() const override { return link_.stats(); }
  std::uint64_t bytes_sent() const override { return bytes_sent_; }
  std::string device_fault() const override { return fd_ < 0 && wanted_ ? fault_ : std::string(); }
  std::optional<std::uint8_t> identified_version() const override { return link_.version(); }

 private:
  void write(const std::string& frame) {
    if (fd_ < 0) return;
    // Frames are short and the kernel buffer is large; a short write means the link is gone.
    const ssize_t n = ::write(fd_, frame.data(), frame.size());
    if (n > 0) bytes_sent_ += std::uint64_t(n);
    if (n < 0 && errno != EAGAIN) drop(std::strerror(errno));
  }
  // The device went away; poll() reopens it while it is wanted. The reason is the one it went away for, not a
  // failed reopen's (a vanished device path says less).
  void drop(const std::string& why) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    fault_ = gone_ = device_ + " went away (" + why + ")";
  }

  std::string device_;
  unsigned baud_;
  std::uint64_t bytes_sent_ = 0;
  int fd_ = -1;
  ProtocolLink link_;
  std::uint64_t opened_us_ = 0, now_us_ = 0, last_retry_us_ = 0;
  bool wanted_ = false;    // opened by the user and not closed: a lost device is retried
  std::string fault_;      // why the device went away, and why it cannot be opened again
  std::string gone_;       // why it went away
  PortIdentity identity_;  // what the port was when last opened
};

}  // namespace

std::unique_ptr<MotorBoard> make_serial_motor_board(const std::string& device, unsigned baud) {
  return std::make_unique<SerialMotorBoard>(device, baud);
}

}  // namespace aumer::hal

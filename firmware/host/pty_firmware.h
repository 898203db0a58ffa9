// The host build of the motor-board firmware on a pseudo-terminal (Zephyr's native_sim model): the real board
// code against the simulated drive train, bytes paced at the line's baud rate. `aumer-firmware` runs it as a
// process; the console's simulated robot runs it on a thread so the rendered camera can see the body move.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "firmware/board.h"
#include "firmware/host/sim_port.h"

namespace aumer::firmware {

class PtyFirmware {
 public:
  explicit PtyFirmware(long baud = protocol::kDefaultBaud, const sim::WorldSettings& world = {});
  ~PtyFirmware();
  PtyFirmware(const PtyFirmware&) = delete;
  PtyFirmware& operator=(const PtyFirmware&) = delete;

  // Creates the pty (raw mode, held open so clients may come and go). With a non-empty `link`, also makes it
  // a symbolic link to the device: a stale link (to a device that is gone) is replaced; a link to a live
  // device (another instance's pty) or any other file is refused. The destructor removes the link only while
  // it still points at this pty. False with a reason.
  bool open(const std::string& link, std::string& error);
  const std::string& device() const { return device_; }

  // One tick at `now_us` (monotonic): the board's service and the physics in 1 ms substeps over the time
  // since the last tick (a stall is caught up on, and counted by the world, never handed to one giant step),
  // then the bytes that came meanwhile, at the baud rate, then bytes out.
  void tick(std::uint64_t now_us);
  // Ticks every millisecond of wall-clock time until `stop()` returns true; `after_tick` runs after each.
  void run(const std::function<bool()>& stop,
           const std::function<void(std::uint64_t now_us)>& after_tick = {});

  // Fault injection: a cut line moves no bytes either way (the board keeps running, so its watchdog acts).
  void set_line_cut(bool cut) { line_cut_ = cut; }

  SimulatedDriveTrainPort& port() { return port_; }
  const Board& board() const { return board_; }

 private:
  SimulatedDriveTrainPort port_;
  BoardConfig config_;
  Board board_;
  double bytes_per_us_;
  double rx_credit_ = 0, tx_credit_ = 0;
  std::uint64_t last_us_ = 0;
  std::atomic<bool> line_cut_{false};
  long baud_;
  // The client last set the pty to another speed than this board's baud (its termios, read at every tick):
  // the bytes then reach each side as a UART at the wrong rate samples them, garbage, so that a wrong
  // motor_board.baud is rehearsed on the host as on a serial line (it had simply worked on a pty).
  bool other_baud_ = false;
  std::uint32_t garble_state_ = 0x9e3779b9u;  // the wrong-rate bytes' pseudo-random part
  int master_ = -1, slave_ = -1;
  std::string device_, link_;
  int link_lock_ = -1;  // LINK.lock, held while serving: a live instance's link is its own (pty_link.h)
};

std::uint64_t monotonic_us();

}  // namespace aumer::firmware

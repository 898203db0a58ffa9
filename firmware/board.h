// The motor-board firmware (thesis §3.3.3, Appendix C.1; PROTOCOL.md): two PI wheel-speed loops (eq. 4.67 in
// fixed point), encoder speed measurement with the velocity-sensor lag (eq. 4.46), the serial protocol,
// command watchdog, battery supervision. Portable: no heap, no exceptions, no floating point in the loop;
// the hardware is reached only through BoardPort, implemented by the host port (pty + simulated drive train)
// and the MCU port.
#pragma once

#include <cstddef>
#include <cstdint>

#include "firmware/protocol.h"

namespace aumer::firmware {

// The hardware the firmware drives.
class BoardPort {
 public:
  virtual std::int32_t encoder_counts(int wheel) = 0;        // 0 left, 1 right; since power-up
  virtual void set_drive(int wheel, std::int16_t duty) = 0;  // −255…255 of the supply
  virtual void enable_drivers(bool on) = 0;                  // off: bridges open, wheels coast
  virtual std::uint16_t battery_millivolts() = 0;
  virtual void uart_write(const char* data, std::size_t length) = 0;
  // Bytes written and not yet handed to the UART (the transmit queue's depth; the UART's own holding and
  // shift registers, two bytes at most, are not counted).
  virtual std::size_t uart_pending() = 0;

 protected:
  ~BoardPort() = default;  // never owned through this interface (and no heap on the MCU)
};

// Constant configuration (kept apart from the mutable state, as in Zephyr's drivers).
struct BoardConfig {
  std::uint32_t control_period_us = 65600;      // T_s, Table 4.2
  std::uint32_t baud = protocol::kDefaultBaud;  // the line's rate: bounds the telemetry period
  std::uint8_t default_kc = 8;                  // direct synthesis for λ = 0.2 s (core/model/speed_loop.h)
  std::uint8_t default_ki = 5;
  std::uint8_t sensor_alpha_q8 = 115;      // α_s = 0.45 (eq. 4.46) as 115/256
  std::uint16_t empty_mv = 11300;          // §3.2.4: MAX8211 threshold
  std::uint16_t empty_release_mv = 11500;  // hysteresis before leaving E
  std::uint16_t low_mv = 11800;
  std::uint16_t half_mv = 12300;
  std::uint16_t state_hysteresis_mv = 50;  // F/H/L: a state improves only this far past its threshold
  std::int32_t counts_per_wheel_rev = protocol::kCountsPerWheelRev;
};

struct BoardCounters {
  std::uint32_t frames_ok = 0;
  std::uint32_t frames_rejected = 0;
  std::uint32_t watchdog_stops = 0;
  std::uint32_t drive_faults = 0;
  // Replies (<N…>, <I…>) dropped because kReplyQueueDepth were waiting for the line already (a flood of bad
  // or <Q> frames; see Board::queue_reply).
  std::uint32_t replies_dropped = 0;
};

class Board {
 public:
  Board(const BoardConfig& config, BoardPort& port);

  // Feeds one received byte at time `now_us`.
  void receive(char byte, std::uint64_t now_us);
  // A byte the UART received with an error (framing, parity, break, overrun): its frame is rejected.
  void receive_error();
  // Runs what is due: the control period and the telemetry period. Call at least every millisecond (the MCU
  // port: every 100 µs tick).
  void service(std::uint64_t now_us);

  bool enabled() const { return enabled_; }
  bool check_mode() const { return check_mode_; }
  std::uint16_t telemetry_ms() const { return telemetry_ms_; }
  // True from a watchdog stop until the next valid <S>: the drive is held at zero, the PI loop does not run.
  bool watchdog_stopped() const { return watchdog_stopped_; }
  // True from a park (a wheel oscillating about rest while told to stop) until the next non-zero reference:
  // the drive is held at zero, the PI loop does not run.
  bool parked() const { return parked_; }
  // True from a drive cut (a wheel driven for a second without turning its way: flat out and slow or turning
  // back, or at a quarter of full duty with no encoder count; blocked, or its encoder unplugged or wired the
  // other way round) until a zero reference or a disable: the drive is held at
  // zero, the PI loop does not run, and non-zero references are not taken.
  bool drive_faulted() const { return drive_fault_; }
  std::int16_t reference_mradps(int wheel) const { return reference_[wheel]; }
  std::int16_t measured_mradps(int wheel) const { return static_cast<std::int16_t>(measured_[wheel]); }
  std::int16_t duty(int wheel) const { return duty_[wheel]; }
  char battery_state() const { return battery_state_; }
  const BoardCounters& counters() const { return counters_; }

 private:
  void handle(const protocol::Frame& frame, std::uint64_t now_us);
  void reject(char id, protocol::Reject reason);
  void send(const char* data, std::size_t length) { port_.uart_write(data, length); }
  // A reply to the host: a rejection (`id`, `reason`) or the identity. It waits in the reply
  // queue and goes to the UART (send_waiting_replies, from here and every service()) when the transmit queue
  // is empty, or when the queue with it drains no more than kReplyOverrunBytes after the next telemetry set
  // is due, and then never past kMaxReplyBacklogBytes. It is encoded then, in the check mode of that moment:
  // a reply queued before a <K1> and sent after it is checked, as the host then reads. A reply is dropped,
  // and counted, only when kReplyQueueDepth wait already. Why: replies are drawn by what the host sends,
  // telemetry by the clock. A host flooding the line with bad frames (each <> draws a 5-byte <N?1>, more
  // than it took to send) filled the transmit buffer with NAKs, and the telemetry sets behind them were
  // dropped whole (firmware review; BoardLine.AFloodOfBadFramesAtTheLineRateLeavesTheTelemetryOnTime: 4 of
  // 151 sets in 10 s reached the host). Replies now take the line's spare time, a set waits at most for one
  // reply's overrun (10 bytes, 10.4 ms at 9600 baud), and a lone reply goes at once (the host reads a missing
  // <NR3> as its period in force).
  void queue_reply(bool identity, char id = 0, protocol::Reject reason = protocol::Reject::kMalformed);
  void send_waiting_replies();
  void check_watchdog(std::uint64_t now_us);
  void control_step(std::uint64_t now_us);
  void send_telemetry();
  void set_enabled(bool on, std::uint64_t now_us);
  void stop_drive();
  void update_battery(bool at_power_up = false);

  const BoardConfig& config_;
  BoardPort& port_;
  // The latest time receive() or service() was given (receive_error has none).
  std::uint64_t last_now_us_ = 0;
  static constexpr int kReplyQueueDepth = 8;
  // The longest reply, checked: <I0103*XX>.
  static constexpr std::size_t kReplyOverrunBytes =
      static_cast<std::size_t>(protocol::frame_bytes('I', protocol::Direction::kBoardToHost, true));
  // Replies never fill the port's transmit buffer past this (with a set and a reply it stays within the MCU
  // port's 511 bytes and the host port's): a long period's line time would, and the port drop whole frames.
  static constexpr std::size_t kMaxReplyBacklogBytes = 128;
  struct Reply {
    bool identity;  // <I…>; otherwise <N…> for the rejected frame's identifier and the reason
    char id;
    protocol::Reject reason;
  };
  Reply reply_queue_[kReplyQueueDepth] = {};
  int reply_first_ = 0, replies_waiting_ = 0;
  protocol::FrameParser parser_{protocol::Direction::kHostToBoard};
  bool enabled_ = false;
  bool check_mode_ = false;
  bool watchdog_stopped_ = false;
  std::uint8_t kc_, ki_;
  std::int16_t reference_[2] = {0, 0};
  std::int32_t measured_[2] = {0, 0};  // filtered, mrad/s
  std::int32_t last_counts_[2] = {0, 0};
  std::int32_t last_error_[2] = {0, 0};
  std::int32_t output_q8_[2] = {0, 0};  // PI output × 256 (eq. 4.67 accumulates here)
  std::int16_t duty_[2] = {0, 0};
  std::uint16_t watchdog_ms_ = protocol::kDefaultWatchdogMs;
  std::uint16_t telemetry_ms_ = protocol::kDefaultTelemetryMs;
  std::uint64_t last_speed_command_us_ = 0;
  // Standstill: told to stop (both references zero), once a wheel's speed has reversed twice, or has not
  // slowed over half a second, the drive is held at zero duty (a brake) and the PI rests until a non-zero
  // reference (control_step).
  bool parked_ = false;
  bool stopping_ = false;  // both references went to zero from motion, and the PI brakes
  // Its progress (control_step): control periods since the stop, and each wheel's speed at the last check.
  std::uint32_t stopping_periods_ = 0;
  std::int32_t stop_check_speed_[2] = {0, 0};
  static constexpr std::uint32_t kStopCheckUs = 500000;
  static constexpr std::int32_t kCreepMradps = 20;
  int reversals_[2] = {0, 0};
  // Driving: control periods each wheel has been driven without turning its way (control_step).
  bool drive_fault_ = false;
  std::uint32_t not_turning_periods_[2] = {0, 0};
  static constexpr std::uint32_t kDriveFaultUs = 1000000;
  int last_sign_[2] = {0, 0};
  std::uint64_t next_control_us_ = 0;
  std::uint64_t next_telemetry_us_ = 0;
  std::uint16_t battery_mv_ = 0;
  char battery_state_ = 'F';
  static constexpr std::uint32_t kEmptyReadings = 4;  // in a row below empty_mv: state E
  std::uint32_t low_readings_ = 0;
  BoardCounters counters_;
};

}  // namespace aumer::firmware

// In-process simulated motor board: the real firmware code (firmware/board) and the simulated drive train,
// stepped in simulated time, the bytes of PROTOCOL.md passing both ways at the line's baud rate. For
// deterministic, faster-than-real-time runs (`aumer sim`, tests).
#pragma once

#include <memory>

#include "firmware/board.h"
#include "firmware/host/sim_port.h"
#include "hal/motor_board.h"
#include "hal/protocol_link.h"

namespace aumer::hal {

class SimMotorBoard final : public MotorBoard {
 public:
  explicit SimMotorBoard(const sim::WorldSettings& world = {}, unsigned baud = protocol::kDefaultBaud);

  // Advances the board and the world to `now_us` (the board's service and 1 ms physics steps).
  void advance_to(std::uint64_t now_us);
  firmware::SimulatedDriveTrainPort& port() { return port_; }
  sim::World& world() { return port_.world(); }
  const sim::World& world() const { return port_.world(); }
  std::uint64_t now_us() const { return now_us_; }
  const firmware::Board& board() const { return *board_; }
  // Fault injection: a cut line carries no bytes either way; a power cycle restarts the firmware from its
  // power-up state (disabled, default watchdog and gains, no check mode, encoder counters at 0).
  void set_line_cut(bool cut) { line_cut_ = cut; }
  // Only the board → host wire cut: commands still arrive, no telemetry comes back.
  void set_telemetry_cut(bool cut) { telemetry_cut_ = cut; }
  void power_cycle_board() {
    port_.zero_encoder_counts();
    board_ = std::make_unique<firmware::Board>(config_, port_);
  }

  bool open(std::string&) override;
  void close() override { open_ = false; }
  void poll(std::uint64_t now_us) override { advance_to(now_us); }
  void send_speed(std::int16_t l, std::int16_t r) override { queue(link_.speed(l, r)); }
  void send_gains(std::uint8_t kc, std::uint8_t ki) override { queue(link_.gains(kc, ki)); }
  void send_enable(bool on) override { queue(link_.flag('E', on)); }
  void send_watchdog(std::uint16_t ms) override { queue(link_.u16('W', ms)); }
  void send_check_mode(bool on) override;
  void send_identify() override { queue(link_.identify()); }
  std::optional<MotorTelemetry> latest() const override { return link_.latest(); }
  LinkState link_state(std::uint64_t now_us) const override;
  const LinkStats& stats() const override { return link_.stats(); }
  std::uint64_t bytes_sent() const override { return bytes_sent_; }
  std::optional<std::uint8_t> identified_version() const override { return link_.version(); }

 private:
  void queue(const std::string& bytes);
  firmware::SimulatedDriveTrainPort port_;
  firmware::BoardConfig config_;
  std::unique_ptr<firmware::Board> board_;
  bool line_cut_ = false, telemetry_cut_ = false;
  ProtocolLink link_;
  std::string to_board_;
  std::uint64_t bytes_sent_ = 0;  // every byte queued for the board since it was made
  bool open_ = false;
  double bytes_per_us_;
  double rx_credit_ = 0, tx_credit_ = 0;
  std::uint64_t now_us_ = 0;
};

}  // namespace aumer::hal

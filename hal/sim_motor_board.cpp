// In-process simulated motor board; see sim_motor_board.h.
#include "hal/sim_motor_board.h"

#include <algorithm>

namespace aumer::hal {

SimMotorBoard::SimMotorBoard(const sim::WorldSettings& world, unsigned baud)
    : port_(world),
      config_([baud] {
        firmware::BoardConfig config;
        config.baud = baud;  // the board bounds the telemetry period by the line's rate
        return config;
      }()),
      board_(std::make_unique<firmware::Board>(config_, port_)),
      bytes_per_us_(baud / 10.0 / 1e6) {}

bool SimMotorBoard::open(std::string&) {
  open_ = true;
  return true;
}

void SimMotorBoard::queue(const std::string& bytes) {
  if (!open_) return;
  to_board_ += bytes;
  bytes_sent_ += bytes.size();
}

void SimMotorBoard::send_check_mode(bool on) {
  queue(link_.check_mode_frame(on));
  link_.set_check_mode(on);
}

void SimMotorBoard::advance_to(std::uint64_t now_us) {
  if (now_us_ == 0) now_us_ = now_us;
  while (now_us_ + 1000 <= now_us) {
    now_us_ += 1000;
    // Bytes travel at the line rate in both directions (8N1: ten bit times each).
    rx_credit_ = std::min(rx_credit_ + 1000 * bytes_per_us_, 64.0);
    tx_credit_ = std::min(tx_credit_ + 1000 * bytes_per_us_, 64.0);
    std::size_t sent = 0;
    while (rx_credit_ >= 1.0 && sent < to_board_.size()) {
      if (!line_cut_) board_->receive(to_board_[sent], now_us_);
      ++sent;
      rx_credit_ -= 1.0;
    }
    to_board_.erase(0, sent);
    board_->service(now_us_);
    port_.step_physics(1e-3);
    if (tx_credit_ >= 1.0) {
      const std::string bytes = port_.take_transmit(static_cast<std::size_t>(tx_credit_));
      tx_credit_ -= double(bytes.size());
      if (open_ && !line_cut_ && !telemetry_cut_) link_.receive(bytes.data(), bytes.size(), now_us_);
    }
  }
}

LinkState SimMotorBoard::link_state(std::uint64_t now_us) const {
  if (!open_) return LinkState::kClosed;
  const std::uint64_t last = link_.last_frame_us();
  if (last == 0) return LinkState::kWaiting;
  // Asked about a time before the last frame (the world runs a step ahead of the engine): not silent.
  return now_us > last + 500000 ? LinkState::kSilent : LinkState::kUp;
}

}  // namespace aumer::hal

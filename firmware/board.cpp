// Motor-board firmware logic; see board.h.
#include "firmware/board.h"

#include "firmware/encoder.h"

namespace aumer::firmware {
namespace {

constexpr std::int32_t kMaxDuty = 255;
constexpr std::int32_t kMaxOutputQ8 = kMaxDuty * 256;
constexpr std::int32_t kMaxCountsPerPeriod = 1 << 20;

std::int32_t clamp32(std::int32_t v, std::int32_t lo, std::int32_t hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

}  // namespace

Board::Board(const BoardConfig& config, BoardPort& port) : config_(config), port_(port) {
  kc_ = config.default_kc;
  ki_ = config.default_ki;
  // A line slower than 9600 baud cannot carry a telemetry set every 66 ms (at 4800 baud one takes 79 ms, and
  // the replies fell behind by 1.7 s in 10 s: review): the period starts at the shortest the line carries.
  if (telemetry_ms_ < protocol::min_telemetry_ms(config.baud, false))
    telemetry_ms_ = static_cast<std::uint16_t>(protocol::min_telemetry_ms(config.baud, false));
  for (int w = 0; w < 2; ++w)
    last_counts_[w] = port_.encoder_counts(w);
  port_.enable_drivers(false);
  update_battery(/*at_power_up=*/true);
}

void Board::receive(char byte, std::uint64_t now_us) {
  last_now_us_ = now_us;
  const protocol::ParseEvent event = parser_.feed(byte);
  if (event.kind == protocol::ParseEvent::Kind::kRejected) {
    reject(event.id, event.reason);
  } else if (event.kind == protocol::ParseEvent::Kind::kFrame) {
    handle(parser_.frame(), now_us);
  }
}

void Board::receive_error() {
  const protocol::ParseEvent event = parser_.line_error();
  if (event.kind == protocol::ParseEvent::Kind::kRejected) reject(event.id, event.reason);
}

void Board::reject(char id, protocol::Reject reason) {
  ++counters_.frames_rejected;
  queue_reply(false, id, reason);
}

void Board::queue_reply(bool identity, char id, protocol::Reject reason) {
  if (replies_waiting_ == kReplyQueueDepth) {
    ++counters_.replies_dropped;
    return;
  }
  reply_queue_[(reply_first_ + replies_waiting_) % kReplyQueueDepth] = {identity, id, reason};
  ++replies_waiting_;
  send_waiting_replies();
}

void Board::send_waiting_replies() {
  if (replies_waiting_ == 0) return;  // called every service(): every 100 µs tick on the MCU
  // Before the first service() no set is scheduled yet: the first comes a period after it.
  const std::uint64_t next_set_us =
      next_telemetry_us_ != 0 ? next_telemetry_us_ : last_now_us_ + std::uint64_t(telemetry_ms_) * 1000;
  // 32-bit arithmetic (the Cortex-M3 has no 64-bit divide): the wait is at most one period, ≤ 1 s.
  const std::uint32_t until_set_us =
      next_set_us > last_now_us_ ? static_cast<std::uint32_t>(next_set_us - last_now_us_) : 0;
  const std::size_t line_bytes = until_set_us / (protocol::kBitsPerByte * 1000000u / config_.baud);
  std::size_t room = line_bytes + kReplyOverrunBytes;
  if (room > kMaxReplyBacklogBytes) room = kMaxReplyBacklogBytes;
  while (replies_waiting_ > 0) {
    const Reply& reply = reply_queue_[reply_first_];
    char out[protocol::kMaxFrameBytes];
    const std::size_t length =
        reply.identity
            ? protocol::encode_identity(out, protocol::kVersion,
                                        protocol::kFeatureWatchdog | protocol::kFeatureCrc, check_mode_)
            : protocol::encode_reject(out, reply.id, reply.reason, check_mode_);
    const std::size_t pending = port_.uart_pending();
    if (pending > 0 && pending + length > room) return;
    send(out, length);
    reply_first_ = (reply_first_ + 1) % kReplyQueueDepth;
    --replies_waiting_;
  }
}

// References, PI state and drive output to zero at once, whatever the encoders report: a stop must not depend
// on the feedback (with a failed encoder reading 0, the PI would otherwise hold its last duty).
void Board::stop_drive() {
  reference_[0] = reference_[1] = 0;
  for (int w = 0; w < 2; ++w) {
    output_q8_[w] = 0;
    last_error_[w] = 0;
    duty_[w] = 0;
    port_.set_drive(w, 0);
  }
  stopping_ = false;
  stopping_periods_ = 0;
  for (int w = 0; w < 2; ++w)
    reversals_[w] = last_sign_[w] = 0;
  not_turning_periods_[0] = not_turning_periods_[1] = 0;
}

void Board::set_enabled(bool on, std::uint64_t now_us) {
  stop_drive();
  parked_ = false;  // the PI holds zero, and parks like after any stop
  drive_fault_ = false;
  enabled_ = on;
  watchdog_stopped_ = false;
  last_speed_command_us_ = now_us;
  port_.enable_drivers(on);
}

void Board::handle(const protocol::Frame& frame, std::uint64_t now_us) {
  using protocol::Reject;
  switch (frame.id) {
    case 'S': {
      const std::int16_t left = frame.s16(0), right = frame.s16(4);
      if (left > protocol::kMaxSpeedRefMradps || left < -protocol::kMaxSpeedRefMradps ||
          right > protocol::kMaxSpeedRefMradps || right < -protocol::kMaxSpeedRefMradps)
        return reject('S', Reject::kOutOfRange);
      if (!enabled_) return reject('S', Reject::kNotEnabled);
      if (drive_fault_) {  // held at zero until told to stop: a command renews the watchdog, nothing more
        last_speed_command_us_ = now_us;
        if (left != 0 || right != 0) break;
        drive_fault_ = false;
      }
      if (left == 0 && right == 0) {
        if (reference_[0] != 0 || reference_[1] != 0) stopping_ = true;  // from motion: the PI brakes
      } else {
        parked_ = false;
        stopping_ = false;
        stopping_periods_ = 0;
        for (int w = 0; w < 2; ++w)
          reversals_[w] = last_sign_[w] = 0;
      }
      reference_[0] = left;
      reference_[1] = right;
      last_speed_command_us_ = now_us;
      watchdog_stopped_ = false;
      break;
    }
    case 'G':
      kc_ = static_cast<std::uint8_t>(frame.hex(0, 2));
      ki_ = static_cast<std::uint8_t>(frame.hex(2, 2));
      break;
    case 'E': {
      const char flag = frame.payload[0];
      if (flag != '0' && flag != '1') return reject('E', Reject::kOutOfRange);
      if (flag == '1' && battery_state_ == 'E') return reject('E', Reject::kNotEnabled);
      // <E1> while enabled changes nothing: a host that says its settings again (after a link loss, every
      // second while it hears nothing) must not stop a driving robot until its next <S> (review).
      if (flag == '1' && enabled_) break;
      set_enabled(flag == '1', now_us);
      break;
    }
    case 'W': {
      const std::uint32_t ms = frame.hex(0, 4);
      if (ms < protocol::kMinWatchdogMs || ms > protocol::kMaxWatchdogMs)
        return reject('W', Reject::kOutOfRange);
      watchdog_ms_ = static_cast<std::uint16_t>(ms);
      break;
    }
    case 'R': {
      const std::uint32_t ms = frame.hex(0, 4);
      // Also refused: a period shorter than one telemetry set takes on the line at this baud rate and check
      // mode (the frames would queue without bound). The old period stays.
      if (ms < protocol::min_telemetry_ms(config_.baud, check_mode_) || ms > protocol::kMaxTelemetryMs)
        return reject('R', Reject::kOutOfRange);
      telemetry_ms_ = static_cast<std::uint16_t>(ms);
      next_telemetry_us_ = now_us + std::uint64_t(telemetry_ms_) * 1000;
      break;
    }
    case 'K': {
      const char flag = frame.payload[0];
      if (flag != '0' && flag != '1') return reject('K', Reject::kOutOfRange);
      // Checked frames are longer: refused while the present period could not carry them.
      if (flag == '1' && telemetry_ms_ < protocol::min_telemetry_ms(config_.baud, true))
        return reject('K', Reject::kOutOfRange);
      check_mode_ = flag == '1';
      parser_.require_check(check_mode_);
      break;
    }
    case 'Q':
      queue_reply(/*identity=*/true);
      break;
    default:
      return reject(frame.id, Reject::kUnknown);
  }
  ++counters_.frames_ok;
}

void Board::update_battery(bool at_power_up) {
  battery_mv_ = port_.battery_millivolts();
  // Empty only after kEmptyReadings readings in a row below the threshold (at power-up, the first): one
  // reading is one ADC sample at a random phase of the PWM's load, and one low one disabled a driving robot
  // whose battery stood at 11.7 V (review). Four control periods are 262 ms.
  low_readings_ = battery_mv_ < config_.empty_mv ? low_readings_ + 1 : 0;
  const bool empty = at_power_up ? low_readings_ > 0 : low_readings_ >= kEmptyReadings;
  if (battery_state_ == 'E' && battery_mv_ < config_.empty_release_mv)
    return;  // stays empty until it recovers
  auto state_at = [&](std::int32_t mv) {
    return mv < config_.empty_mv  ? (empty ? 'E' : 'L')
           : mv < config_.low_mv  ? 'L'
           : mv < config_.half_mv ? 'H'
                                  : 'F';
  };
  auto rank = [](char state) { return state == 'F' ? 3 : state == 'H' ? 2 : state == 'L' ? 1 : 0; };
  // Down at once, up only kStateHysteresisMv past the threshold: a battery at 12.30 V under a varying load
  // flipped between F and H seven times in 0.9 s (operator tryout), and the console's bar with it.
  const char down = state_at(battery_mv_);
  const char up = state_at(std::int32_t(battery_mv_) - config_.state_hysteresis_mv);
  if (rank(down) < rank(battery_state_) || battery_state_ == 'E')
    battery_state_ = down;
  else if (rank(up) > rank(battery_state_))
    battery_state_ = up;
}

// Watchdog: when commands stop, the drive goes to zero directly and stays there until a new <S> (the drivers
// stay enabled, so a zero duty brakes: the MCU port holds both bridge inputs low). The PI loop does not run
// meanwhile, so nothing the encoders report can drive the wheels. Checked at every service call (every
// millisecond), not only at the control period: a 50 ms watchdog cut the drive 51–115 ms after the last <S>
// when checked every 65.6 ms (review), 51 ms now.
// A command may carry a later stamp than this call (the host port receives a tick's bytes at its end and then
// runs the periods it covered): such a command is fresh, not 584 000 years old (unsigned wrap).
void Board::check_watchdog(std::uint64_t now_us) {
  if (enabled_ && !watchdog_stopped_ && now_us > last_speed_command_us_ &&
      now_us - last_speed_command_us_ > std::uint64_t(watchdog_ms_) * 1000) {
    stop_drive();
    watchdog_stopped_ = true;
    ++counters_.watchdog_stops;
  }
}

void Board::control_step(std::uint64_t now_us) {
  update_battery();
  if (battery_state_ == 'E' && enabled_) set_enabled(false, now_us);
  check_watchdog(now_us);
  for (int w = 0; w < 2; ++w) {
    // Speed from the encoder increment over the period, then the sensor lag of eq. 4.46.
    // The increment modulo 2^32 (the counter wraps), bounded by far more than the wheels can turn in a
    // period (2 200 counts at PROTOCOL's 3.16 rad/s) so that the product below cannot overflow.
    const std::int32_t counts = port_.encoder_counts(w);
    const std::int32_t delta =
        clamp32(count_difference(counts, last_counts_[w]), -kMaxCountsPerPeriod, kMaxCountsPerPeriod);
    last_counts_[w] = counts;
    const std::int64_t raw =
        static_cast<std::int64_t>(delta) * 6283185307LL /
        (static_cast<std::int64_t>(config_.counts_per_wheel_rev) * config_.control_period_us);
    measured_[w] =
        static_cast<std::int32_t>((static_cast<std::int64_t>(config_.sensor_alpha_q8) * measured_[w] +
                                   (256 - config_.sensor_alpha_q8) * raw) /
                                  256);
    if (!enabled_ || watchdog_stopped_ || parked_ || drive_fault_) continue;
    if (stopping_ && reference_[0] == 0 && reference_[1] == 0) {
      const int sign = (measured_[w] > 0) - (measured_[w] < 0);
      if (sign != 0 && last_sign_[w] != 0 && sign != last_sign_[w]) ++reversals_[w];
      if (sign != 0) last_sign_[w] = sign;
    }
    // eq. 4.67: u_k = u_{k−1} + k_c·(e_k − e_{k−1}) + k_i·e_k, gains ÷ 256. Clamping the accumulated output
    // is the anti-wind-up: the incremental form never integrates past saturation.
    const std::int32_t error = reference_[w] - measured_[w];
    output_q8_[w] =
        clamp32(output_q8_[w] + kc_ * (error - last_error_[w]) + ki_ * error, -kMaxOutputQ8, kMaxOutputQ8);
    last_error_[w] = error;
    duty_[w] = static_cast<std::int16_t>(output_q8_[w] / 256);
    port_.set_drive(w, duty_[w]);
    // Driven without turning its way, for a second: a fault (review of the MCU port: with an encoder
    // unplugged or wired the other way round the PI ran that motor at full duty for as long as commands came,
    // and the watchdog never fires while they do; a blocked wheel burns its motor). Either
    //  - flat out, and under a quarter of the reference in its direction: a healthy wheel passes a quarter of
    //    a full reversal at full duty within one plant time constant (T_p = 0.104 s, eq. 4.35, with the
    //    default drive train); or
    //  - at a quarter of full duty or more (3 V, five times the friction voltage of eq. 4.55) with not one
    //    encoder count: an encoder that reads nothing under gains that never reach full duty (Ki 0, or the
    //    thesis' Kc 2 / Ki 1 at a slow reference: 15 s before the first rule, review).
    const bool flat_out = output_q8_[w] >= kMaxOutputQ8 || output_q8_[w] <= -kMaxOutputQ8;
    const std::int32_t along = reference_[w] > 0 ? measured_[w] : -measured_[w];
    const std::int32_t asked = reference_[w] > 0 ? reference_[w] : -reference_[w];
    const std::int32_t magnitude = duty_[w] < 0 ? -duty_[w] : duty_[w];
    const bool not_turning = (flat_out && 4 * along < asked) || (4 * magnitude >= kMaxDuty && delta == 0);
    not_turning_periods_[w] = reference_[w] != 0 && not_turning ? not_turning_periods_[w] + 1 : 0;
  }
  const std::uint32_t fault_periods =
      (kDriveFaultUs + config_.control_period_us - 1) / config_.control_period_us;
  if (enabled_ && !drive_fault_ &&
      (not_turning_periods_[0] >= fault_periods || not_turning_periods_[1] >= fault_periods)) {
    stop_drive();  // both wheels: one driven alone would spin the robot on the spot
    drive_fault_ = true;
    ++counters_.drive_faults;
  }
  // Parking: told to stop, a wheel whose speed has gone through zero both ways is no longer braking but
  // oscillating about rest (gains the loop cannot carry: Kc 255 rocks a stopped robot at ±0.4 rad/s for as
  // long as the host sends zero). The drive is then held at zero duty, a brake, until a non-zero reference.
  // A stop that slows monotonically, or overshoots once, never parks: the PI's own stop is left as it was.
  //
  // And a stop must make progress. The incremental PI pulls its output to zero only through k_i·e: with Ki 0
  // a wheel told to stop kept the duty it had after the proportional step, and rolled on at ~1.9 rad/s for as
  // long as the host sent zero (operator tryout: Stop in the console, the robot drove on). So:
  //  - with Ki 0 a stop parks at once (that PI cannot bring its output back to zero);
  //  - at each check (every kStopCheckUs rounded up to whole control periods: 8, 0.52 s, at 65.6 ms), a
  //    wheel still turning faster than kCreepMradps that has not slowed by a tenth since the last check
  //    parks the drive, and so does a wheel at rest still driven at a quarter of full duty or more (blocked
  //    against something: with e = 0 the PI holds its output, however the gains, and the motor would push,
  //    and lurch once freed).
  // A PI that brakes, however slowly (the thesis gains halve the speed about every second), is left to its
  // own stop, as it ran.
  if (enabled_ && !parked_ && !watchdog_stopped_ && stopping_ && reference_[0] == 0 && reference_[1] == 0) {
    const std::uint32_t window = (kStopCheckUs + config_.control_period_us - 1) / config_.control_period_us;
    bool stalled = ki_ == 0;
    if (stopping_periods_ % window == 0) {
      for (int w = 0; w < 2; ++w) {
        const std::int32_t speed = measured_[w] < 0 ? -measured_[w] : measured_[w];
        const std::int32_t duty = duty_[w] < 0 ? -duty_[w] : duty_[w];
        if (stopping_periods_ > 0 && speed > kCreepMradps && 10 * speed > 9 * stop_check_speed_[w])
          stalled = true;
        if (stopping_periods_ > 0 && speed <= kCreepMradps && 4 * duty >= kMaxDuty) stalled = true;
        stop_check_speed_[w] = speed;
      }
    }
    if (stalled) {
      stop_drive();
      parked_ = true;
    } else {
      ++stopping_periods_;
    }
  }
  if (enabled_ && !parked_ && (reversals_[0] >= 2 || reversals_[1] >= 2)) {
    stop_drive();
    parked_ = true;
  }
}

void Board::send_telemetry() {
  char out[protocol::kMaxFrameBytes];
  send(out, protocol::encode_speed(out, static_cast<std::int16_t>(measured_[0]),
                                   static_cast<std::int16_t>(measured_[1]), check_mode_));
  // Positions read now, not at the last control period, so P frames are current at any telemetry rate.
  send(out, protocol::encode_positions(out, port_.encoder_counts(0), port_.encoder_counts(1), check_mode_));
  send(out, protocol::encode_battery(out, battery_mv_, battery_state_, check_mode_));
}

void Board::service(std::uint64_t now_us) {
  last_now_us_ = now_us;
  if (next_control_us_ == 0) next_control_us_ = now_us + config_.control_period_us;
  if (next_telemetry_us_ == 0) next_telemetry_us_ = now_us + std::uint64_t(telemetry_ms_) * 1000;
  check_watchdog(now_us);
  while (now_us >= next_control_us_) {
    control_step(now_us);
    next_control_us_ += config_.control_period_us;
  }
  if (now_us >= next_telemetry_us_) {
    send_telemetry();
    next_telemetry_us_ += std::uint64_t(telemetry_ms_) * 1000;
    if (next_telemetry_us_ <= now_us) next_telemetry_us_ = now_us + std::uint64_t(telemetry_ms_) * 1000;
  }
  send_waiting_replies();
}

}  // namespace aumer::firmware

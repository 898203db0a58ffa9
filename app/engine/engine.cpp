// The engine's control step; see engine.h.
#include "app/engine/engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/control/drive_command.h"
#include "core/model/drive_train.h"
#include "core/model/kinematics.h"

namespace aumer::app {
namespace {

odometry::OdometryGeometry rig_geometry(const VehicleConfig& vehicle) {
  return {vehicle.wheel_radius_m, vehicle.half_wheelbase_m,
          model::derive(vehicle.drive_train()).counts_per_wheel_rev};
}

// A camera fault as an event: the backends' texts name the camera ("camera file:…"), others get the prefix.
std::string camera_event_text(const std::string& fault) {
  return fault.rfind("camera", 0) == 0 ? fault : "camera: " + fault;
}

std::string tuning_text(const TrackerTuning& t) {
  char text[128];
  std::snprintf(text, sizeof text, "tuning: lateral target %.3f m, look-ahead %.3f m, tension %.3f m",
                t.lateral_target_m, t.lookahead_m, t.tension_m);
  return text;
}

}  // namespace

Engine::Engine(const AumerConfig& config, hal::MotorBoard& board, hal::Camera& camera)
    : config_(config),
      board_(board),
      camera_(camera),
      power_(board),
      estimator_(config.estimator_settings()),
      geometry_(rig_geometry(config.vehicle)),
      drive_geometry_{config.vehicle.wheel_radius_m, config.vehicle.half_wheelbase_m,
                      config.vehicle.max_wheel_speed_radps},
      command_period_us_(protocol::kDefaultTelemetryMs * 1000u),
      dead_reckoning_("enc", true, odometry::VisionUse::kNone, geometry_) {
  snapshot_.kc = config.motor_board.kc;  // motor_board.gains
  snapshot_.ki = config.motor_board.ki;
  control::NavigatorSettings nav;
  nav.cruise_speed_mps = config.control.speed_mps;
  // A frame is late only after the camera's own period and latency have passed.
  nav.features_grace_s =
      std::max(0.6, 1.0 / config.camera_source.rate_hz + config.camera_source.latency_s + 0.3);
  nav.features_stop_s = nav.features_grace_s + 2.0;
  navigator_ = control::Navigator(nav);
  snapshot_.tuning = {config.control.lateral_target_m, config.control.lookahead_m, config.control.tension_m};
  snapshot_.camera_name = camera.describe();
}

bool Engine::open(std::uint64_t now_us, std::string& error, bool board_may_come_later) {
  if (!board_.open(error)) {
    if (!board_may_come_later) {
      // The camera is tried too, so that one failed start names both (operator tryout: a config with neither
      // there named the board, and the next start, once it was plugged in, the camera).
      std::string camera_error;
      if (!camera_.open(camera_error)) snapshot_.camera_fault = camera_error;
      return false;
    }
    // As an unplugged board: tried again every second. Not "link lost": it never had one (operator tryout).
    board_.retry_later();
    snapshot_.now_us = now_us;
    snapshot_.link_fault = "motor board: " + error + " (tried again every second; motor_board.port)";
    note(snapshot_.link_fault);
    link_lost_ = true;
    error.clear();
  }
  std::string camera_error;
  if (!camera_.open(camera_error)) {
    snapshot_.camera_fault = camera_error;
    camera_faulted_since_frame_ = true;
    camera_fault_since_us_ = now_us;
  }
  board_.poll(now_us);
  configure_board();
  board_.send_speed(0, 0);
  last_command_us_ = last_reconfigure_us_ = now_us;
  // Until the first frame the pose is dead reckoning from the origin, with a wide covariance.
  filter_.reset(now_us, Eigen::Vector3d::Zero(),
                Eigen::Vector3d(0.25, 1.0, 0.1).asDiagonal().toDenseMatrix());
  return true;
}

void Engine::configure_board() {
  board_.send_check_mode(config_.motor_board.check_mode);
  // While motors turned off are braked (finish_motors_off), the brake is kept: the 50 ms watchdog, the
  // drivers on (an <E0> now would let the wheels coast: review, the link-down reconfigure cut the brake).
  const bool braking = motors_off_pending_since_us_ != 0;
  board_.send_watchdog(braking
                           ? protocol::kMinWatchdogMs
                           : static_cast<std::uint16_t>(std::lround(config_.motor_board.watchdog_s * 1000)));
  board_.send_gains(snapshot_.kc, snapshot_.ki);
  board_.send_enable(braking || snapshot_.motors_enabled);
}

void Engine::begin_shutdown(std::uint64_t now_us) {
  if (shutting_down_) return;
  shutting_down_ = true;
  shutdown_began_us_ = now_us;
  snapshot_.now_us = now_us;
  snapshot_.shutting_down = true;
  // A camera fault that changed within 10 s of the last one noted was not said yet (a short recording's
  // end after its skipped frames): the events end with what the camera last reported.
  const std::string& fault = snapshot_.camera_fault;
  if (camera_fault_noted_ && !fault.empty() && fault != noted_camera_fault_) note(camera_event_text(fault));
  if (navigator_.mode() == control::Mode::kAuto) note("autonomous: stopped: shutting down");
  navigator_.stop();
  snapshot_.mode = navigator_.mode();
  snapshot_.auto_state = navigator_.state();
  snapshot_.manual_v_mps = snapshot_.manual_omega_radps = 0.0;
  manual_stamp_us_ = 0;
  snapshot_.cmd_v_mps = snapshot_.cmd_omega_radps = 0.0;
  snapshot_.cmd_left_mradps = snapshot_.cmd_right_mradps = 0;
  board_.send_speed(0, 0);
  board_.send_watchdog(protocol::kMinWatchdogMs);  // then silence: its watchdog stop brakes in 50 ms
  last_command_us_ = now_us;
  board_.poll(now_us);
}

bool Engine::shutdown_may_disable() const {
  // (Motors being braked before they go off are still on.)
  if ((!snapshot_.motors_enabled && !motors_off_pending_since_us_) || battery_empty()) return true;
  if (snapshot_.link != hal::LinkState::kUp) return true;
  const auto& t = snapshot_.telemetry;
  // A frame is stamped when it arrives, and it says what the board measured up to a control period before it
  // was sent, on the wire for 42 ms: one that arrived soon after the stop can describe the moment before it
  // (a wheel just starting, read as at rest, review). Only frames from after the watchdog's brake and two
  // telemetry periods count.
  const std::uint64_t settled_us =
      shutdown_began_us_ + protocol::kMinWatchdogMs * 1000u + 2 * command_period_us_;
  return t && t->stamp_us > settled_us && std::abs(t->left_speed_mradps) <= kAtRestMradps &&
         std::abs(t->right_speed_mradps) <= kAtRestMradps;
}

void Engine::shutdown(std::uint64_t now_us) {
  // Braked: by begin_shutdown, or by motors turned off while the wheels turned (both set the 50 ms watchdog).
  const bool braked = shutting_down_ || motors_off_pending_since_us_;
  begin_shutdown(now_us);  // its zero, if it had not been said (every command since has been zero)
  snapshot_.now_us = now_us;
  const auto& t = snapshot_.telemetry;
  char text[200];
  if (snapshot_.board_answered && snapshot_.link != hal::LinkState::kUp && snapshot_.motors_enabled) {
    // Without telemetry the stop cannot be seen; <E0> reaching a board that only cannot be heard would let
    // its wheels coast. Zero speed and then silence: its watchdog brakes them.
    std::snprintf(text, sizeof text,
                  "shutting down: stopped; motors left on to the board's watchdog, which brakes (the motor "
                  "board's link is down: no telemetry to see the wheels stop)");
    note(text);
    board_.poll(now_us);
    return;
  }
  if (!braked || shutdown_may_disable())
    std::snprintf(text, sizeof text, "shutting down: stopped, motors off");
  else if (!t || t->stamp_us <= shutdown_began_us_)
    std::snprintf(text, sizeof text,
                  "shutting down: motors off %.1f s after the stop, with no telemetry since it to see the "
                  "wheels stop",
                  (now_us - shutdown_began_us_) * 1e-6);
  else
    std::snprintf(text, sizeof text,
                  "shutting down: motors off %.1f s after the stop with the wheels still turning (L %+.2f, R "
                  "%+.2f rad/s)",
                  (now_us - shutdown_began_us_) * 1e-6, t->left_speed_mradps * 1e-3,
                  t->right_speed_mradps * 1e-3);
  note(text);
  motors_off_pending_since_us_ = 0;
  board_.send_enable(false);
  // The board keeps a watchdog until told otherwise, and 50 ms would cut the next host's driving into
  // pulses if its <W> were lost (review): the configured one again, harmless now that it is disabled.
  if (braked)
    board_.send_watchdog(static_cast<std::uint16_t>(std::lround(config_.motor_board.watchdog_s * 1000)));
  board_.poll(now_us);
}

void Engine::set_manual(double v_mps, double omega_radps, std::uint64_t stamp_us, bool released) {
  manual_stamp_us_ = stamp_us;
  manual_changed_ |= v_mps != snapshot_.manual_v_mps || omega_radps != snapshot_.manual_omega_radps;
  snapshot_.manual_v_mps = v_mps;
  snapshot_.manual_omega_radps = omega_radps;
  // Let go: an input held through a fault may drive again. Only then, not when a request merely goes stale
  // between two renewals (review: a gamepad held through a lost link, renewed at 4 Hz against a 0.2 s lease,
  // freed itself and drove off) nor on a zero from a lapsed lease (review); and here, not in the next
  // command, so a release and a Start in one UI frame leave no latch behind (review).
  if (released) manual_held_through_fault_ = said_manual_still_held_ = false;
}

bool Engine::start_auto(std::string& reason) {
  bool started = false;
  const auto lease_us = static_cast<std::uint64_t>(config_.control.drive_lease_s * 1e6);
  const bool manual_held = manual_stamp_us_ && snapshot_.now_us <= manual_stamp_us_ + lease_us &&
                           (snapshot_.manual_v_mps != 0.0 || snapshot_.manual_omega_radps != 0.0);
  if (shutting_down_) {
    reason = "the session is shutting down";
  } else if (!snapshot_.motors_enabled) {
    reason = "the motors are disabled: enable them first";  // else ticking them on would drive off by itself
  } else if (manual_held) {
    // Operator tryout: Left held, then F5: autonomous driving started and steered right the whole time the
    // operator held Left. Which of the two drives would be a guess; neither starts.
    reason = "a drive input is held (an arrow key, the mouse drive or the gamepad): release it first";
  } else if (!snapshot_.camera_fault.empty()) {
    // With what to do, as the other refusals (operator tryout: the reason ended at the fault).
    reason =
        "the camera is down: " + snapshot_.camera_fault + "; Start once its frames arrive (camera.source)";
  } else {
    control::NavigatorInputs in = navigator_inputs(snapshot_.now_us);
    // Only here, not in every control step's inputs: a refusal for want of a pose quotes it.
    if (snapshot_.estimate && !snapshot_.estimate->ok) in.last_frame_error = snapshot_.estimate->error;
    if (in.disputing_frames > 0) in.last_frame_error = dispute_text();
    // Its pose was fine but too late to use: the cause is the camera's latency, not the ceiling.
    if (said_too_old_ && snapshot_.estimate && snapshot_.estimate->ok)
      in.last_frame_error = "its pose came older than the filter's " +
                            std::to_string(int(std::lround(filter_.settings().history_s))) +
                            " s of history: the camera's latency is too long";
    started = navigator_.start(in, reason);
  }
  snapshot_.reason = started ? "" : reason;
  if (started) snapshot_.manual_v_mps = snapshot_.manual_omega_radps = 0.0;
  note(started ? "autonomous: started" : "autonomous: Start refused: " + reason);
  snapshot_.mode = navigator_.mode();
  snapshot_.auto_state = navigator_.state();
  return started;
}

void Engine::stop_auto(const std::string& reason) {
  const bool was_auto = navigator_.mode() == control::Mode::kAuto;
  navigator_.stop();
  snapshot_.manual_v_mps = snapshot_.manual_omega_radps = 0.0;
  snapshot_.reason = reason;
  note((was_auto ? "autonomous: stopped: " : "stop: ") + reason);
  command(snapshot_.now_us, 0);  // the stop goes out now, not at the next period
}

void Engine::set_tuning(const TrackerTuning& tuning) {
  snapshot_.tuning = tuning;
  note(tuning_text(tuning));
}

void Engine::set_gains(std::uint8_t kc, std::uint8_t ki) {
  snapshot_.kc = kc;
  snapshot_.ki = ki;
  board_.send_gains(kc, ki);
  note("motor controller gains: Kc " + std::to_string(kc) + ", Ki " + std::to_string(ki));
}

void Engine::set_motors_enabled(bool on) {
  if (on != snapshot_.motors_enabled) motors_changed_us_ = snapshot_.now_us;
  const bool was_enabled = snapshot_.motors_enabled;
  snapshot_.motors_enabled = on;  // from now on nothing drives: every command is zero
  if (!on && navigator_.mode() == control::Mode::kAuto) {
    navigator_.stop();
    note("autonomous: stopped: the motors were disabled");
  }
  // Off while the wheels turn: braked to rest first, as at a quit, then <E0>. The board's drivers off let the
  // wheels coast (operator tryout: 0.21 m in 2.1 s from the cruise, against 0.04 m for Stop), and an operator
  // takes "motors off" for the harder stop. At most kMotorsOffBrakeUs, then off whatever the wheels do.
  const auto& t = snapshot_.telemetry;
  const bool turning = t && (std::abs(t->left_speed_mradps) > kAtRestMradps ||
                             std::abs(t->right_speed_mradps) > kAtRestMradps);
  // Braked as at a quit, by the board's watchdog (50 ms, and no <S> after the zero): braking through the PI
  // took the thesis' gains 0.17 m (README, the quit).
  if (!on && was_enabled && turning && snapshot_.link == hal::LinkState::kUp && !shutting_down_) {
    motors_off_pending_since_us_ = snapshot_.now_us;
    motors_off_link_said_ = false;
    board_.send_speed(0, 0);
    board_.send_watchdog(protocol::kMinWatchdogMs);
    last_command_us_ = snapshot_.now_us;
    note("motors: braking to rest before they are disabled");
    return;
  }
  if (!on && motors_off_pending_since_us_) return;  // off again while braking: the brake goes on (review)
  if (motors_off_pending_since_us_) {               // on again while braking: the configured watchdog back
    motors_off_pending_since_us_ = 0;
    board_.send_watchdog(static_cast<std::uint16_t>(std::lround(config_.motor_board.watchdog_s * 1000)));
  }
  board_.send_enable(on);
  note(on ? "motors: enabled" : "motors: disabled");
}

void Engine::finish_motors_off(std::uint64_t now_us) {
  if (!motors_off_pending_since_us_) return;
  const auto& t = snapshot_.telemetry;
  // Frames from after the watchdog's brake and two telemetry periods (a frame tells what the board measured
  // before it was sent, as in shutdown_may_disable).
  const bool at_rest = t &&
                       t->stamp_us > motors_off_pending_since_us_ + protocol::kMinWatchdogMs * 1000u +
                                         2 * command_period_us_ &&
                       std::abs(t->left_speed_mradps) <= kAtRestMradps &&
                       std::abs(t->right_speed_mradps) <= kAtRestMradps;
  const bool timed_out = now_us >= motors_off_pending_since_us_ + kMotorsOffBrakeUs;
  if (snapshot_.link != hal::LinkState::kUp) {
    // The link down while braking: no <E0>, which reaching a board that only cannot be heard would cut its
    // brake (as at a quit, review); its 50 ms watchdog brakes (configure_board keeps it so). Once the brake
    // has had its time, the drivers go off with the board's next configuration.
    if (!motors_off_link_said_)
      note("motors: the motor board's link went down while braking: left to its watchdog, which brakes");
    motors_off_link_said_ = true;
    if (timed_out) motors_off_pending_since_us_ = 0;
    return;
  }
  if (!at_rest && !timed_out) return;
  char text[160];
  if (at_rest)
    std::snprintf(text, sizeof text, "motors: disabled (the wheels at rest %.2f s after the zero)",
                  (now_us - motors_off_pending_since_us_) * 1e-6);
  else
    std::snprintf(
        text, sizeof text,
        "motors: disabled %.1f s after the zero with the wheels still turning (L %+.2f, R %+.2f rad/s)",
        (now_us - motors_off_pending_since_us_) * 1e-6, t ? t->left_speed_mradps * 1e-3 : 0.0,
        t ? t->right_speed_mradps * 1e-3 : 0.0);
  motors_off_pending_since_us_ = 0;
  motors_off_link_said_ = false;
  board_.send_enable(false);
  // The configured watchdog again, harmless now that the drivers are off (as after a quit's <E0>).
  board_.send_watchdog(static_cast<std::uint16_t>(std::lround(config_.motor_board.watchdog_s * 1000)));
  note(text);
}

bool Engine::steering_pose(control::TrackerPose& pose) const {
  if (config_.control.feedback == Feedback::kVision) {
    // The thesis steered from the last frame's pose (§7.3); y, which vision cannot see, from the odometry.
    if (!snapshot_.estimate || !snapshot_.estimate->ok) return false;
    pose = {snapshot_.estimate->lateral_m, snapshot_.pose.y_m, snapshot_.estimate->heading_rad};
    return true;
  }
  pose = snapshot_.pose;
  return snapshot_.pose_known;
}

control::NavigatorInputs Engine::navigator_inputs(std::uint64_t now_us) const {
  control::NavigatorInputs in;
  in.now_us = now_us;
  in.last_vision_us = last_vision_capture_us_;
  control::TrackerPose pose;
  in.pose_valid = steering_pose(pose);
  in.heading_rad = pose.heading_rad;
  in.battery_empty = battery_empty();
  in.link_up = board_.link_state(now_us) == hal::LinkState::kUp;
  in.camera_down = !snapshot_.camera_fault.empty();
  // Only while its frames come (a held frame, then none for a second, is no check going on: review).
  in.camera_checking = camera_back_held_ && now_us < snapshot_.frame_capture_us + 1000000;
  in.last_frame_us = snapshot_.frame_capture_us;
  // Only while the last frame's pose was gated: frames that give no pose since are features lost (a knocked
  // bracket's frames are gated, then refused by the roll check), and one too old for the filter is no
  // dispute (review).
  in.disputing_frames =
      config_.control.feedback != Feedback::kVision && last_frame_gated_ ? filter_.disputing_frames() : 0;
  return in;
}

void Engine::step(std::uint64_t now_us) {
  const auto started = std::chrono::steady_clock::now();
  // A gap between two steps is a host that did not run the loop (kill -STOP, a frozen VM, swapping): nothing
  // was commanded meanwhile. Said, because the robot then drives on from the present command (integrator
  // tryout: after a 3 s stop of the console the board had braked on its watchdog, and the robot drove off
  // again at the resume with no word of it, the summary's worst step 12 ms).
  // The gap is from one step's start to the next, so a step that itself took long (a device that blocked in
  // it) is named as that, not as the host; and the watchdog only when something was driving (review).
  if (snapshot_.steps > 0 && now_us > snapshot_.now_us) {
    const double gap_s = (now_us - snapshot_.now_us) * 1e-6;
    snapshot_.longest_step_gap_s = std::max(snapshot_.longest_step_gap_s, gap_s);
    if (gap_s >= kStallS) {
      ++snapshot_.stalls;
      char cause[64];
      if (last_step_s_ >= 0.5 * gap_s)
        std::snprintf(cause, sizeof cause, "the step before it took %.2f s", last_step_s_);
      else
        std::snprintf(cause, sizeof cause, "the host stalled");
      const bool driving = snapshot_.link == hal::LinkState::kUp && snapshot_.motors_enabled &&
                           !battery_empty() &&
                           (snapshot_.cmd_left_mradps != 0 || snapshot_.cmd_right_mradps != 0);
      // The board's watchdog counts from the last <S> it got, not from the last step.
      const double since_command_s = (now_us - last_command_us_) * 1e-6;
      const char* consequence =
          !driving ? "nothing was driving"
          : since_command_s > config_.motor_board.watchdog_s
              ? "no command meanwhile, so the board's watchdog braked the wheels; driving goes on from now"
              : "the last command held meanwhile";
      char text[240];
      std::snprintf(text, sizeof text, "no control step for %.2f s (%s): %s", gap_s, cause, consequence);
      snapshot_.now_us = now_us;
      note(text);
    }
  }
  snapshot_.now_us = now_us;
  snapshot_.shutting_down = shutting_down_;
  ++snapshot_.steps;
  board_.poll(now_us);
  if (const auto telemetry = board_.latest(); telemetry && telemetry->stamp_us != last_telemetry_stamp_)
    on_telemetry(*telemetry);
  // The link first: a board back from a reset is configured (enabled) before the step's first command, else
  // that command meets a disabled board (<NS5>) and the return is logged after the tracking it allowed.
  snapshot_.link = board_.link_state(now_us);
  if (!shutting_down_) finish_motors_off(now_us);  // with the link as it is now
  // A board that was reset or unplugged has forgotten its settings, and a lost <K1> leaves the two ends
  // disagreeing on checks: while the link is down, say them again every second; once more when it is back.
  const bool up = snapshot_.link == hal::LinkState::kUp;
  // The link's changes are events: the log must say when the robot drove blind of its wheels. A board that
  // never answered is one too (tryout: a port that was not the motor board gave a silent, "ok" session), and
  // a link back is one whichever way it went down (a reopened device passes through kWaiting).
  // A device that went away (an unplugged adapter: EIO) is said as such, not as a board keeping silent.
  const std::string device_fault =
      snapshot_.link == hal::LinkState::kSilent ? board_.device_fault() : std::string();
  if (previous_link_ == hal::LinkState::kUp && snapshot_.link == hal::LinkState::kSilent) {
    snapshot_.link_fault =
        "motor board link lost: no telemetry, so no odometry until it is back" +
        (device_fault.empty() ? std::string() : " (" + device_fault + "; retried every second)");
    note(snapshot_.link_fault);
    link_lost_ = true;
    ++snapshot_.link_losses;
    // One zero, then silence: a line broken only from the board still carries it, and the board brakes at
    // once instead of at its watchdog, half a second on (integrator tryout: 0.5 s, about 0.12 m, later).
    board_.send_speed(0, 0);
  }
  // Each different reason once while the board has never answered (review: a board missing at the start that
  // turned up silent had no "no answer", its missing device being the one event said). Once one is said, it
  // is weighed again every step, so a device that goes away, or frames that begin, change it (review).
  // A board that sends frames without checks is there (integrator tryout: one without the CRC extension read
  // "no answer … not the motor board"). A board that boots after the port opened sends some before it hears
  // <K1> (review: a normal board switched on late was told to turn checks off): they are sent for at once,
  // and named only when they go on arriving for 1.5 s, across <K1>s. What it means is not known: it did not
  // take <K1>.
  const std::uint32_t unchecked = board_.stats().frames_unchecked;
  if (unchecked != unchecked_count_) {
    if (!unchecked_since_us_ && !up) {
      unchecked_since_us_ = now_us;
      reconfigure_now_ = true;  // <K1> now, not within the second
    }
    unchecked_count_ = unchecked;
    last_unchecked_us_ = now_us;
  }
  // A run of them ends with the link up, or with a pause of half a second (review: a stray run long before
  // left its start set, and a later board was named at once).
  if (up || (unchecked_since_us_ && now_us >= last_unchecked_us_ + 500000)) unchecked_since_us_ = 0;
  const bool unchecked_only = !snapshot_.board_answered && snapshot_.link == hal::LinkState::kSilent &&
                              device_fault.empty() && unchecked_since_us_ &&
                              now_us >= unchecked_since_us_ + 1500000 && now_us < last_unchecked_us_ + 500000;
  if (!snapshot_.board_answered && snapshot_.link == hal::LinkState::kSilent &&
      (previous_link_ == hal::LinkState::kWaiting || !said_unanswered_.empty() || unchecked_since_us_)) {
    const app::DeviceSource& port = config_.motor_board.port;
    const std::string where = port.is_sim() ? std::string("the simulated board's pty") : port.target;
    const std::string text =
        !device_fault.empty() ? "motor board: " + device_fault + " before it answered; retried every second"
        : unchecked_only
            ? "motor board: its frames on " + where +
                  " carry no check: it did not take <K1> (a board without the CRC extension, or one that "
                  "does "
                  "not hear the host); check the line, or set motor_board.check_mode: false"
        : board_.stats().frames_echoed > 0 || (board_.stats().frames_speed > 0 &&
                                               board_.stats().frames_speed == board_.stats().frames_received)
            ? "motor board: no answer on " + where +
                  ": only frames of the host's own form came back (<S…>, no telemetry): a line that echoes "
                  "what it is sent (a loopback, or not the motor board)"
            : "motor board: no answer on " + where +
                  " (not the motor board, another baud rate than motor_board.baud, or not powered)";
    // While such frames are still being weighed (under 1.5 s), "no answer" would be wrong: the board is there
    // (review: a board without checks read "no answer" first).
    const bool weighing = unchecked_since_us_ && !unchecked_only && device_fault.empty();
    if (!weighing) {
      if (text != said_unanswered_) note(text);
      snapshot_.link_fault = text;
      said_unanswered_ = text;
    }
    link_lost_ = true;
  }
  const bool back = up && link_lost_;
  // A board's first answer is not a link back (operator tryout: "link back" for a board never up).
  if (back) note(snapshot_.board_answered ? "motor board link back" : "motor board answered: link up");
  if (up) snapshot_.link_fault.clear();
  if (up) snapshot_.board_answered = true;
  // Not while braking to shut down: <W> and <E1> again would undo the brake (begin_shutdown).
  if (!shutting_down_ && (back || (!up && (reconfigure_now_ || now_us - last_reconfigure_us_ >= 1000000)))) {
    configure_board();
    last_reconfigure_us_ = now_us;
    reconfigure_now_ = false;
  }
  if (up) link_lost_ = false;
  previous_link_ = snapshot_.link;
  snapshot_.link_stats = board_.stats();
  note_rejections(now_us);
  note_line_noise(now_us);
  bool commanded = false;
  if (auto frame = camera_.grab(now_us)) {
    const std::uint64_t capture_us = frame->capture_us;
    if (camera_faulted_since_frame_) {
      // A frame after a fault: another camera, or the same one set back on its bracket. Its roll is checked
      // afresh, from this frame on (review: reset after it, the first frame was tracked unchecked). The
      // fault may have cleared steps before this frame arrives (a camera plugged back reports no fault from
      // the moment it opens; its first frame comes a latency later), so it is remembered until a frame.
      camera_faulted_since_frame_ = false;
      roll_check_.clear();
      roll_check_every_frame_ = camera_back_ = true;
      last_roll_beyond_ = roll_refused_ = false;
    }
    on_frame(std::move(*frame));
    if (snapshot_.estimate && snapshot_.estimate->ok) {
      command(now_us, capture_us);  // a new pose acts at once
      commanded = true;
    }
  }
  note_camera_fault(camera_.fault(), now_us);
  snapshot_.power = power_.status(now_us);
  // An empty battery is an event once (the board disables its drivers and refuses every speed until it is
  // charged; review: the refusals were the only word of it, every 5 s).
  if (battery_empty() && !said_battery_empty_) {
    char text[96];
    std::snprintf(text, sizeof text, "battery empty (%.2f V): the board has disabled its drivers; charge it",
                  snapshot_.power.voltage_v);
    note(text);
  }
  said_battery_empty_ = battery_empty();
  if (!commanded && (manual_changed_ || now_us - last_command_us_ >= command_period_us_)) {
    command(now_us, 0);
  } else if (speed_waiting_ && !shutting_down_ && !motors_off_pending_since_us_ &&
             board_.link_state(now_us) != hal::LinkState::kSilent) {
    send_speed_paced(now_us);  // the newest command, which waited for the line
  }
  manual_changed_ = false;
  // The filter's uncertainty as it is now, every step: the steps before the first command read 0 (certain)
  // beside a pose not yet known (a CLI audit).
  const auto& cov = filter_.state().covariance;
  snapshot_.sigma_x_m = std::sqrt(cov(0, 0));
  snapshot_.sigma_heading_rad = std::sqrt(cov(2, 2));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  snapshot_.worst_step_s = std::max(snapshot_.worst_step_s, took);
  last_step_s_ = took;
}

void Engine::note_camera_fault(const std::string& fault, std::uint64_t now_us) {
  // A camera's fault is an event once it has lasted half a second (a frame skipped now and then is none), a
  // change of it at most every 10 s (a recording's unusable frames name themselves one by one), and its end
  // whenever it was one: the log says when vision went blind, and when it came back (review).
  if (fault.empty()) {
    if (camera_fault_noted_) note("camera back: frames arriving");
    camera_fault_noted_ = false;
  } else {
    if (snapshot_.camera_fault.empty()) camera_fault_since_us_ = now_us;
    // An outage, not a frame skipped now and then (a recording's unreadable frame, review: one in three held
    // every pose for a median and stopped the robot): half a second, as for the event.
    if (now_us >= camera_fault_since_us_ + 500000) camera_faulted_since_frame_ = true;
    const bool due = camera_fault_noted_
                         ? fault != noted_camera_fault_ && now_us >= camera_fault_noted_us_ + 10000000
                         : now_us >= camera_fault_since_us_ + 500000;
    if (due) {
      note(camera_event_text(fault));
      noted_camera_fault_ = fault;
      camera_fault_noted_us_ = now_us;
      camera_fault_noted_ = true;
    }
  }
  snapshot_.camera_fault = fault;
}

void Engine::note_rejections(std::uint64_t now_us) {
  // The board's refusals are events (tryout: a board that refused every command looked healthy), the first
  // at once and then at most one every 5 s with the count. <NS5> (speed while not enabled) is expected while
  // the host has the drivers disabled, within half a second of a change, or with the battery empty (the board
  // then disables them itself; that is an event of its own); otherwise it is the board's doing.
  const hal::LinkStats& stats = snapshot_.link_stats;
  const std::uint32_t refused = stats.rejections - rejections_seen_;
  const std::uint32_t not_enabled = stats.speed_refused_not_enabled - not_enabled_seen_;
  rejections_seen_ = stats.rejections;
  not_enabled_seen_ = stats.speed_refused_not_enabled;
  const bool expected = !snapshot_.motors_enabled || battery_empty() || now_us < motors_changed_us_ + 500000;
  const std::uint32_t unexpected = refused - (expected ? std::min(refused, not_enabled) : 0);
  unreported_rejections_ += unexpected;
  // The refusal to name: the last of this poll's, or with the <NS5>s expected the last of the others.
  if (unexpected) {
    rejection_to_name_ = expected ? stats.last_other_rejection : stats.last_rejection;
    rejected_id_to_name_ = expected ? stats.last_other_rejected_id : stats.last_rejected_id;
  }
  if (!unreported_rejections_ || (rejection_noted_us_ && now_us - rejection_noted_us_ < 5000000)) return;
  const char* why = "";
  switch (rejection_to_name_) {
    case protocol::Reject::kMalformed:
      why = "malformed";
      break;
    case protocol::Reject::kUnknown:
      why = "unknown to the board";
      break;
    case protocol::Reject::kOutOfRange:
      why = "out of the board's range";
      break;
    case protocol::Reject::kCheckFailed:
      // The host checks every frame it sends when check_mode is on, so a failed check is then bytes changed
      // on the line (integrator tryout: corrupted frames were blamed on the configuration).
      why =
          config_.motor_board.check_mode
              ? "its check failed: bytes changed on the way to the board (electrical noise, a loose or "
                "too long cable, or another baud rate than motor_board.baud)"
              : "its check failed: the board wants checked frames (it took <K1>) and motor_board.check_mode "
                "is off";
      break;
    case protocol::Reject::kNotEnabled:
      why = "the drivers are not enabled (the board's battery empty, or the board reset?)";
      break;
    default:
      why = "for no stated reason";
      break;
  }
  note("motor board refused " + std::to_string(unreported_rejections_) + " command" +
       (unreported_rejections_ == 1 ? "" : "s") + "; the last, <" + std::string(1, rejected_id_to_name_) +
       ">: " + why);
  unreported_rejections_ = 0;
  rejection_noted_us_ = now_us;
}

void Engine::note_line_noise(std::uint64_t now_us) {
  // Bytes from the board that made no valid frame (a checked frame whose check failed, garbage), those
  // without a check aside (named as a board without the extension): an event at most every 5 s. They were
  // counted only in the window's status bar; headless, and in the log, a noisy line looked clean
  // (integrator tryout).
  const hal::LinkStats& stats = snapshot_.link_stats;
  const std::uint32_t noise = stats.frames_malformed - stats.frames_unchecked;
  if (noise == noise_said_ || (noise_noted_us_ && now_us - noise_noted_us_ < 5000000)) return;
  note("motor board line: " + std::to_string(noise - noise_said_) + " stretch" +
       (noise - noise_said_ == 1 ? "" : "es") +
       " of bytes from the board made no valid frame and were dropped (noise on the line, a loose cable, "
       "or another baud rate than motor_board.baud)");
  noise_said_ = noise;
  noise_noted_us_ = now_us;
}

void Engine::on_telemetry(const hal::MotorTelemetry& telemetry) {
  double dt = last_telemetry_stamp_ ? (telemetry.stamp_us - last_telemetry_stamp_) * 1e-6 : 0.0;
  last_telemetry_stamp_ = telemetry.stamp_us;
  snapshot_.telemetry = telemetry;
  // The counters' increments are motion only if they come from the same run of the board. A board that
  // restarted (reset, power cycle, a new board on the port) counts from 0 again, and its first counts read as
  // a drive back to where it started (operator tryout: the pose leapt 0.3 m and 42° when the board came
  // back). Two signs of it: after a silence, both counters back within a twentieth of a turn of 0 from
  // further; or, at any time, increments larger than twice the gearmotor's unloaded speed (PROTOCOL's <S>
  // limit) could turn the wheels since the last counts, plus a tenth of a turn for telemetry arriving
  // bunched. The motion of a board that only went quiet (a cut line) is counted: the same run, same counters.
  // (Two plain counts and a flag rather than an optional pair: GCC's -Wmaybe-uninitialized misreads the
  // optional under the sanitizers.)
  bool counted = false;
  std::int32_t left_increment = 0, right_increment = 0;
  if (last_counts_) {
    auto wrapped = [](std::int32_t now, std::int32_t before) {  // 32-bit counters wrap
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(now) - static_cast<std::uint32_t>(before));
    };
    left_increment = wrapped(telemetry.left_counts, last_counts_->first);
    right_increment = wrapped(telemetry.right_counts, last_counts_->second);
    counted = true;
    const double per_turn = geometry_.counts_per_wheel_rev;
    auto turns = [&](std::int32_t a, std::int32_t b) {
      return std::max(std::abs(double(a)), std::abs(double(b))) / per_turn;
    };
    const double increment_turns = turns(left_increment, right_increment);
    const bool restarted = previous_link_ == hal::LinkState::kSilent &&
                           turns(telemetry.left_counts, telemetry.right_counts) < 0.05 &&
                           turns(last_counts_->first, last_counts_->second) > 0.1;
    const bool impossible = increment_turns > 2 * protocol::kMaxSpeedRefMradps * 1e-3 * dt / (2 * M_PI) + 0.1;
    if (restarted || impossible) {
      if (restarted) {
        note(
            "motor board: its wheel counters restarted from 0 (the board was reset while the link was "
            "down); odometry goes on from the new counts");
      } else {
        char text[256];
        std::snprintf(
            text, sizeof text,
            "motor board: its wheel counters jumped %.1f turns in %.2f s, more than the wheels can turn "
            "(most likely the board restarted); odometry goes on from the new counts, and the board is "
            "configured again",
            increment_turns, dt);
        note(text);
      }
      counted = false;
      dead_reckoning_.rebase();
      wheel_monitor_.reset();  // a new board's wheels, from rest
      dt = 0;
      // Autonomous driving does not carry on across a restart (the motion lost with it, a board that may
      // restart again): it stops, and a new Start is the operator's (review).
      // A jump without a silence is a restart's likeliest sign, not proof of one (integrator tryout: a board
      // paused for 2 s was called restarted).
      if (navigator_.mode() == control::Mode::kAuto)
        stop_auto(restarted ? "the motor board restarted"
                            : "the motor board's wheel counters jumped (most likely it restarted)");
      // A board restarted without the link going quiet has forgotten its settings (enable, watchdog, gains,
      // checks) as one that did; the link-back path below says them again for the other case.
      if (impossible && !restarted && !shutting_down_) configure_board();
    }
  }
  // The wheels against the commands in force: autonomous driving stops when they do not follow (it would
  // say "tracking" on the spot); a driver by hand is told once.
  // Not judged while the board has its drivers off for a known reason (the motors disabled, the battery
  // empty: the review saw an empty battery blamed on the wheels); a zero command ends an episode.
  const bool drivers_off = !snapshot_.motors_enabled || battery_empty();
  const std::string not_following = wheel_monitor_.update(
      dt, drivers_off ? 0.0 : snapshot_.cmd_left_mradps * 1e-3,
      drivers_off ? 0.0 : snapshot_.cmd_right_mradps * 1e-3, telemetry.left_speed_mradps * 1e-3,
      telemetry.right_speed_mradps * 1e-3, !drivers_off);
  snapshot_.wheels_uncommanded = wheel_monitor_.uncommanded();
  if (!not_following.empty()) {
    if (wheel_monitor_.said_uncommanded())
      note("motor board: " + not_following);
    else if (navigator_.mode() == control::Mode::kAuto)
      stop_auto(not_following);
    else
      note("manual driving: " + not_following);
  }
  dead_reckoning_.on_telemetry(telemetry.left_counts, telemetry.right_counts,
                               telemetry.left_speed_mradps * 1e-3, telemetry.right_speed_mradps * 1e-3, dt);
  if (counted) {
    const double metres_per_count = 2 * M_PI * geometry_.wheel_radius_m / geometry_.counts_per_wheel_rev;
    const double dl = left_increment * metres_per_count;
    const double dr = right_increment * metres_per_count;
    filter_.predict(telemetry.stamp_us, 0.5 * (dl + dr), (dr - dl) / (2 * geometry_.half_wheelbase_m));
  }
  last_counts_ = std::make_pair(telemetry.left_counts, telemetry.right_counts);
  const auto& mean = filter_.state().mean;
  snapshot_.pose = {mean.x(), mean.y(), mean.z()};
}

std::string Engine::dispute_text() const {
  const Eigen::Vector2d& off = filter_.dispute();
  char text[256];
  std::snprintf(text, sizeof text,
                "it disagrees with the odometry by %+.3f m and %+.1f° (%d frames so far that agree with each "
                "other: the pose is found again on %d or more over %.0f s or more, with no drift)",
                off(0), off(1) * 180 / M_PI, filter_.disputing_frames(), filter_.settings().relocalise_frames,
                filter_.settings().relocalise_after_s);
  return text;
}

std::string Engine::frozen_camera(const cv::Mat& gray, const odometry::Pose2& odo) {
  bool same = !gray.empty() && !previous_picture_.empty() && previous_picture_.size() == gray.size() &&
              previous_picture_.type() == gray.type();
  for (int row = 0; same && row < gray.rows; ++row)
    same = std::memcmp(previous_picture_.ptr(row), gray.ptr(row), gray.cols * gray.elemSize()) == 0;
  // A uniform picture (a covered lens, the lights off) is no frozen camera: the estimator says what it sees.
  // Looked at only for a picture seen before (not on every frame).
  if (same) {
    double lowest = 0, highest = 0;
    cv::minMaxLoc(gray, &lowest, &highest);
    same = lowest < highest;
  }
  if (!same) {
    if (frozen_said_) note("camera: the pictures change again");
    frozen_said_ = false;
    previous_picture_ = gray.clone();  // a copy: a driver may hand out the same buffer, refilled
    odometry_at_picture_ = odo;
    same_picture_frames_ = 1;
    return {};
  }
  ++same_picture_frames_;
  const double moved_m = std::hypot(odo.x_m - odometry_at_picture_.x_m, odo.y_m - odometry_at_picture_.y_m);
  const double turned_rad =
      std::abs(std::remainder(odo.heading_rad - odometry_at_picture_.heading_rad, 2 * M_PI));
  if (moved_m <= 0.05 && turned_rad <= 2 * M_PI / 180) return {};
  char why[240];
  std::snprintf(
      why, sizeof why,
      "camera frozen: %llu frames of the same picture while the wheels moved %.2f m and turned %.1f° (a "
      "stalled camera or driver, or a recording of one still)",
      static_cast<unsigned long long>(same_picture_frames_), moved_m, turned_rad * 180 / M_PI);
  if (!frozen_said_) note(std::string("vision: no pose taken: ") + why);
  frozen_said_ = true;
  return why;
}

void Engine::on_frame(hal::CameraFrame&& frame) {
  ++snapshot_.frames;
  if (previous_frame_capture_us_ && frame.capture_us > previous_frame_capture_us_) {
    const double rate = 1e6 / double(frame.capture_us - previous_frame_capture_us_);
    snapshot_.frame_rate_hz = snapshot_.frame_rate_hz > 0 ? 0.9 * snapshot_.frame_rate_hz + 0.1 * rate : rate;
  }
  previous_frame_capture_us_ = frame.capture_us;
  // Frames scaled to the configured size, said once a size: `aumer estimate` refuses such an image, and the
  // console had driven on them without a word (integrator tryout, 640 × 480 frames and a 320 × 240 config).
  if (!frame.scaled_from.empty() && frame.scaled_from != said_scaled_from_) {
    said_scaled_from_ = frame.scaled_from;
    char text[400];
    std::snprintf(
        text, sizeof text,
        "camera: its frames are %dx%d, scaled to the configured %dx%d (camera.width, camera.height): "
        "the intrinsics hold only if that mode is the calibrated view scaled, not a crop of it; "
        "calibrate at %dx%d to be sure",
        frame.scaled_from.width, frame.scaled_from.height, frame.gray.cols, frame.gray.rows,
        frame.scaled_from.width, frame.scaled_from.height);
    note(text);
  }
  const auto started = std::chrono::steady_clock::now();
  const odometry::Pose2& odo = dead_reckoning_.pose();
  vision::PoseEstimate estimate;
  const std::string frozen = frozen_camera(frame.gray, odo);
  if (!frozen.empty()) {
    estimate.ok = false;  // no estimate, and the roll check's state as it was: nothing new was seen
    estimate.error = frozen;
  } else if (vision::is_thesis(config_.estimator_method)) {
    estimate = vision::estimate_thesis(config_.estimator_settings(), frame.gray,
                                       vision::thesis_variant(config_.estimator_method));  // C.3, no tracking
  } else {
    // The mount's roll is checked against the cross tees on every frame until a pose is taken (at the start,
    // after 5 s without one, and after the camera comes back), then once a second (a bracket knocked on the
    // way), and on every frame after a reading near the limit (beyond RollCheck::kClearFraction of it) or
    // while the readings refuse poses: a roll the config does not know gives confident wrong poses (README).
    // One frame's reading depends on where it is taken (±0.4°), so the readings of several places, and of
    // several frames at one, are judged together (vision::RollCheck). A checking frame runs the full search,
    // about five times a tracked one; a ceiling without tees (scene.cross_tee_spacing_m 0) has nothing to
    // check.
    const vision::EstimatorSettings& settings = estimator_.settings();
    constexpr std::uint64_t kPoseLongLostUs = 5000000;
    if (snapshot_.pose_known && !pose_long_lost_ &&
        frame.capture_us > last_vision_capture_us_ + kPoseLongLostUs) {
      // Once a loss: a robot standing still must be able to clear a camera set straight again.
      pose_long_lost_ = roll_check_every_frame_ = true;
      roll_check_.forget_other_places();
    }
    const bool check_roll = settings.ceiling.cross_tee_spacing_m > 0 &&
                            (roll_check_every_frame_ || roll_refused_ || last_roll_beyond_ ||
                             frame.capture_us >= last_roll_check_us_ + kRollCheckPeriodUs);
    if (check_roll) last_roll_check_us_ = frame.capture_us;
    if (!check_roll && snapshot_.estimate && snapshot_.estimate->ok) {
      const vision::TrackingPrior prior =
          snapshot_.estimate->predict(odo.heading_rad - dead_reckoned_at_frame_.heading_rad,
                                      odo.x_m - dead_reckoned_at_frame_.x_m, config_.scene);
      estimate = estimator_.estimate(frame.gray, &prior);
    } else {
      estimate = estimator_.estimate(frame.gray, nullptr, check_roll);
    }
    if (std::isfinite(estimate.roll_offset_rad)) {
      // A frame whose tees are not seen changes nothing: it must not end the every-frame checking a reading
      // beyond the limit began (review).
      roll_check_.add(estimate.roll_offset_rad, odo.x_m, odo.y_m);
      last_roll_beyond_ = std::abs(estimate.roll_offset_rad) >
                          vision::RollCheck::kClearFraction * settings.max_roll_offset_rad;
    }
    const bool was_refused = roll_refused_;
    roll_refused_ = roll_check_.refuses(settings.max_roll_offset_rad);
    bool held = false;  // a pose held back for a median of the roll
    constexpr double kDeg = 180.0 / M_PI;
    char why[320];
    if (roll_refused_) {
      const double median_rad = roll_check_.judged_rad();
      char where[80];
      if (roll_check_.judged_by_places())
        std::snprintf(where, sizeof where, "of the last %zu places checked", roll_check_.places());
      else
        std::snprintf(where, sizeof where, "here (%zu frames)", roll_check_.frames_here());
      // Within the limit, the refusal is the hysteresis's: said so, not "more than" the limit.
      char than[80];
      if (std::abs(median_rad) > settings.max_roll_offset_rad)
        std::snprintf(than, sizeof than, "more than %.2f°", settings.max_roll_offset_rad * kDeg);
      else
        std::snprintf(than, sizeof than, "not yet back within %.2f° after more than %.2f°",
                      vision::RollCheck::kClearFraction * settings.max_roll_offset_rad * kDeg,
                      settings.max_roll_offset_rad * kDeg);
      std::snprintf(
          why, sizeof why,
          "the cross tees %s show the camera rolled a median %+.2f° beyond mount.roll_deg (%.2f°), %s: "
          "set mount.roll_deg to about %.1f",
          where, median_rad * kDeg, settings.mount.roll_rad * kDeg, than,
          (settings.mount.roll_rad + median_rad) * kDeg);
      if (!was_refused) note(std::string("vision: no pose taken: ") + why);
      if (estimate.ok) {
        estimate.ok = false;
        estimate.error = why;
      }
    } else if (estimate.ok && (!snapshot_.pose_known || camera_back_) && check_roll &&
               !roll_check_.here_median_rad() && !roll_check_.median_rad()) {
      // A pose is taken only once a median can judge the roll (three frames where the camera stands, or three
      // places), not from the first frame that reads under the limit: at the start, and when the camera comes
      // back from an outage (perhaps knocked on its bracket, and the filter's gate is wide after odometry
      // alone; the navigator names that wait as the camera's). Three frames: 0.1 s at 30 Hz, 1 s at the
      // thesis' 2 Hz. After 5 s without a pose from the same camera, the frames are checked, not held: its
      // place's readings are kept (forget_other_places), and the wait would read "ceiling features lost".
      held = true;
      std::snprintf(
          why, sizeof why, "checking the mount's roll: %zu of %zu readings here so far (this frame %+.2f°)",
          roll_check_.frames_here(), vision::RollCheck::kMinReadings, estimate.roll_offset_rad * kDeg);
      estimate.ok = false;
      estimate.error = why;
    }
    if (!roll_refused_ && was_refused) {
      std::snprintf(why, sizeof why, "vision: the cross tees' median roll is back within %.2f° (%+.2f°)",
                    vision::RollCheck::kClearFraction * settings.max_roll_offset_rad * kDeg,
                    roll_check_.judged_rad() * kDeg);
      note(why);
    }
    if (estimate.ok && check_roll) roll_check_every_frame_ = false;  // a checked frame gave the pose
    if (estimate.ok) pose_long_lost_ = false;
    camera_back_held_ = camera_back_ && held;
  }
  if (estimate.ok) camera_back_ = false;  // (the thesis method has no roll to check: its first pose ends it)
  snapshot_.estimate_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  dead_reckoned_at_frame_ = odo;
  bool taken = false;  // the filter took the frame's pose (not gated out, not older than its history)
  if (estimate.ok) {
    ++snapshot_.frames_ok;
    if (!snapshot_.pose_known) {
      // The first frame fixes x and θ; y keeps the odometry's.
      filter_.reset(std::max(last_telemetry_stamp_, frame.capture_us),
                    Eigen::Vector3d(estimate.lateral_m, filter_.state().mean.y(), estimate.heading_rad),
                    Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal().toDenseMatrix());
      snapshot_.pose_known = true;
      last_vision_capture_us_ = frame.capture_us;
      taken = true;
      last_frame_gated_ = false;
      gated_in_a_row_ = 0;
    } else {
      const std::uint64_t capture_us = std::min(frame.capture_us, filter_.state().stamp_us);
      const std::uint64_t disputed_since_us = filter_.disputed_since_us();
      const int disputing = filter_.disputing_frames();
      const auto update = filter_.correct(capture_us, estimate.heading_rad, estimate.lateral_m);
      if (update == fusion::PoseFilter::Update::kRelocalised) {
        const Eigen::Vector3d& jump = filter_.last_jump();
        char text[320];
        std::snprintf(
            text, sizeof text,
            "vision: pose found again %+.3f m aside and %+.1f° round from the odometry's: %d frames "
            "over %.1f s agree with each other and not with it (the robot lifted or pushed, or a "
            "wheel slipped)",
            std::round(jump(0) * 1000) / 1000 + 0.0, std::round(jump(2) * 1800 / M_PI) / 10 + 0.0,
            disputing + 1, (capture_us - disputed_since_us) * 1e-6);
        note(text);
        snapshot_.relocalisations = filter_.relocalised();
      }
      taken = update == fusion::PoseFilter::Update::kApplied ||
              update == fusion::PoseFilter::Update::kRelocalised;
      if (update == fusion::PoseFilter::Update::kTooOld && !said_too_old_) {
        // Silently dropped before: at --latency 3.05 every frame was, "ok" with the filter on odometry alone
        // (researcher tryout).
        char text[224];
        std::snprintf(
            text, sizeof text,
            "vision: a frame captured %.2f s before the latest odometry is older than the filter's "
            "%.0f s of history: its pose is not used (the camera's latency is too long)",
            (filter_.state().stamp_us - std::min(filter_.state().stamp_us, frame.capture_us)) * 1e-6,
            filter_.settings().history_s);
        note(text);
      }
      said_too_old_ = update == fusion::PoseFilter::Update::kTooOld;
      // The navigator's freshness counts the frames the filter took (with ekf feedback): a robot moved by
      // hand had every frame gated, and drove on the odometry's pose as if it were seen. A lone gated frame
      // (an outlier) still counts, as before: at 2 Hz its gap would outlast the grace and slow the robot for
      // nothing (review); the second gated in a row does not.
      last_frame_gated_ = update == fusion::PoseFilter::Update::kGated;
      gated_in_a_row_ = last_frame_gated_ ? gated_in_a_row_ + 1 : taken ? 0 : gated_in_a_row_;
      if (taken || (last_frame_gated_ && gated_in_a_row_ == 1) ||
          config_.control.feedback == Feedback::kVision)
        last_vision_capture_us_ = frame.capture_us;
    }
    snapshot_.filter_gated = filter_.gated();
    const auto& mean = filter_.state().mean;
    snapshot_.pose = {mean.x(), mean.y(), mean.z()};
  }
  if (!estimate.ok) last_frame_gated_ = false;  // no pose: features lost, not a dispute
  snapshot_.frame = frame.gray;
  snapshot_.frame_sequence = frame.sequence;
  snapshot_.frame_capture_us = frame.capture_us;
  snapshot_.estimate_accepted = taken;
  if (snapshot_.estimate_accepted) {
    ++snapshot_.frames_taken;
    snapshot_.last_taken_capture_us = frame.capture_us;
  }
  snapshot_.estimate = std::move(estimate);
}

void Engine::send_speed_paced(std::uint64_t now_us) {
  const double frame_bytes =
      protocol::frame_bytes('S', protocol::Direction::kHostToBoard, config_.motor_board.check_mode);
  const double bytes_per_us = config_.motor_board.baud / (protocol::kBitsPerByte * 1e6);
  // Every byte the line carried since the last call, the <S> frames and the others (<G> as the gains are
  // set, <E>, <W>, <K>, <Q>): on a line the <S> frames keep full, the others' bytes had queued ahead of the
  // next Stop for good (stop 38's list; 20 gain changes while a stick moved every step put it 0.18 s behind).
  const std::uint64_t sent = board_.bytes_sent();
  line_credit_bytes_ -= double(sent - line_bytes_charged_);
  line_bytes_charged_ = sent;
  if (now_us > line_credit_us_)
    line_credit_bytes_ =
        std::min(2 * frame_bytes, line_credit_bytes_ + double(now_us - line_credit_us_) * bytes_per_us);
  line_credit_us_ = std::max(line_credit_us_, now_us);
  if (line_credit_bytes_ < frame_bytes) {
    speed_waiting_ = true;  // the newest command goes at the next step with room
    return;
  }
  speed_waiting_ = false;  // its bytes are charged at the next call, with any other frame's
  board_.send_speed(snapshot_.cmd_left_mradps, snapshot_.cmd_right_mradps);
}

void Engine::command(std::uint64_t now_us, std::uint64_t caused_by_capture_us) {
  last_command_us_ = now_us;
  if (shutting_down_ || motors_off_pending_since_us_) {
    // Braking before the motors go off (a quit, or the motors turned off while the wheels turned): zero, and
    // no <S> to feed the watchdog.
    snapshot_.cmd_v_mps = snapshot_.cmd_omega_radps = 0.0;
    snapshot_.cmd_left_mradps = snapshot_.cmd_right_mradps = 0;
    // A board without the watchdog has only the zero to stop on: said again every period, as a lost one would
    // leave it driving (review).
    if (board_.stats().watchdog_unknown) board_.send_speed(0, 0);
    return;
  }
  const auto& cov = filter_.state().covariance;
  snapshot_.sigma_x_m = std::sqrt(cov(0, 0));
  snapshot_.sigma_heading_rad = std::sqrt(cov(2, 2));
  const auto lease_us = static_cast<std::uint64_t>(config_.control.drive_lease_s * 1e6);
  const bool manual_fresh = manual_stamp_us_ && now_us <= manual_stamp_us_ + lease_us;
  const bool manual_input =
      manual_fresh && (snapshot_.manual_v_mps != 0.0 || snapshot_.manual_omega_radps != 0.0);
  if (manual_input && navigator_.mode() == control::Mode::kAuto) {
    // A held drive input takes over at once, whatever autonomous driving was doing (tracking or stopped): the
    // operator never has to press Stop first to drive.
    navigator_.stop();
    snapshot_.reason = "manual driving took over";
    note("autonomous: stopped: manual driving took over");
  }
  const control::NavigatorOutput nav = navigator_.step(navigator_inputs(now_us));
  snapshot_.mode = navigator_.mode();
  snapshot_.auto_state = navigator_.state();
  // The recovery is an event too: else the console's last event stays "ceiling features lost: slowing" while
  // the robot is back at cruise speed (an operator tryout read it as the present state).
  if (!nav.resumed.empty()) note("autonomous: " + nav.resumed);
  model::BodyVelocity desired{0.0, 0.0};
  snapshot_.spline_valid = false;
  if (nav.reason != snapshot_.reason && !nav.reason.empty()) note("autonomous: " + nav.reason);
  if (snapshot_.mode == control::Mode::kAuto) {
    if (!nav.reason.empty() || nav.drive) snapshot_.reason = nav.reason;
    control::TrackerPose pose;
    if (nav.drive && steering_pose(pose)) {
      const TrackerTuning& t = snapshot_.tuning;
      const control::SteeringCommand steer =
          control::steer(config_.control.controller, pose, t.lateral_target_m, t.lookahead_m, t.tension_m);
      snapshot_.spline = control::make_tracking_spline(
          pose, t.lateral_target_m,
          control::steering_lookahead_m(config_.control.controller, t.lookahead_m, t.tension_m), t.tension_m);
      snapshot_.spline_valid = true;
      snapshot_.spline_degenerate = steer.spline_degenerate;
      snapshot_.degenerate_splines += steer.spline_degenerate;
      // eq. 6.82: ω = κ(0)·v, with the approach held inside the view (a 15° limit against the ±20° stop).
      // aumer's guards (the view-bounded approach, speed regulated by curvature); the thesis law runs as
      // published.
      const bool thesis_law = config_.control.controller == control::Controller::kThesisSpline;
      const double curvature = thesis_law ? steer.curvature_per_m
                                          : control::bound_approach(steer.curvature_per_m, pose.heading_rad);
      const double speed =
          thesis_law ? nav.speed_mps : control::regulated_speed_mps(nav.speed_mps, curvature);
      desired = {speed, curvature * speed};
    }
  } else {
    if (!nav.reason.empty()) snapshot_.reason = nav.reason;  // e.g. the battery stopped an autonomous run
    const bool link_up = board_.link_state(now_us) == hal::LinkState::kUp;
    if (!manual_fresh) snapshot_.manual_v_mps = snapshot_.manual_omega_radps = 0.0;
    if (link_up && manual_fresh) desired = {snapshot_.manual_v_mps, snapshot_.manual_omega_radps};
    // A held input that moves nothing says why, once a hold (tryout: with the motors disabled an arrow did
    // nothing and neither the screen nor the log said so).
    // A board that has not answered yet since the start is not a link down (review), and a hold across
    // that first half second drives once it answers, as a hold does at any start.
    const bool first_answer_due =
        !snapshot_.board_answered && board_.link_state(now_us) == hal::LinkState::kWaiting;
    // For a board that never answered, with why (operator tryout: "the motor board link is down" alone, the
    // reason, a port that does not exist, only in the status bar's tooltip); a lost link was just said.
    // Built only while the link is down: this runs every command step.
    const std::string link_down =
        link_up ? std::string()
                : "the motor board link is down" + (snapshot_.board_answered || snapshot_.link_fault.empty()
                                                        ? std::string()
                                                        : " (" + snapshot_.link_fault + ")");
    const char* ignored = !snapshot_.motors_enabled ? "the motors are disabled"
                          : first_answer_due        ? "the motor board has not answered yet"
                          : !link_up                ? link_down.c_str()
                          : battery_empty() ? "the battery is empty (the board has disabled its drivers)"
                                            : nullptr;
    if (manual_input && ignored && !said_manual_ignored_)
      note(std::string("manual driving ignored: ") + ignored);
    said_manual_ignored_ = manual_input && ignored;
    // A drive input held while it could not act does not act when that ends: only once let go (set_manual's
    // `released`) and pressed again, as after a Stop (integrator tryout: an arrow held through a board
    // restart drove off at 0.2 m/s as the link came back, with no new press).
    if (manual_input && ignored && !first_answer_due) manual_held_through_fault_ = true;
    if (manual_held_through_fault_) {
      desired = {0.0, 0.0};
      if (manual_input && !ignored && !said_manual_still_held_) {
        note(
            "manual driving: what was held while it was ignored does not drive; let go of every drive input "
            "and press again");
        said_manual_still_held_ = true;
      }
    }
  }
  if (!snapshot_.motors_enabled) desired = {0.0, 0.0};
  const control::WheelCommand wheels = control::wheel_command(
      drive_geometry_, desired.v_mps, desired.omega_radps, protocol::kMaxSpeedRefMradps);
  snapshot_.cmd_v_mps = wheels.v_mps;
  snapshot_.cmd_omega_radps = wheels.omega_radps;
  snapshot_.cmd_left_mradps = wheels.left_mradps;
  snapshot_.cmd_right_mradps = wheels.right_mradps;
  // A board that stopped answering gets nothing: commanding into a dead link is how runaways start.
  if (board_.link_state(now_us) != hal::LinkState::kSilent) send_speed_paced(now_us);
  if (caused_by_capture_us && now_us >= caused_by_capture_us) {
    // Capture → command on the wire: the frame's age, then the 10-byte S frame at the line's rate (8N1).
    const double latency_s =
        (now_us - caused_by_capture_us) * 1e-6 + 10 * 10.0 / double(config_.motor_board.baud);
    snapshot_.capture_to_command_s = latency_s;
    snapshot_.capture_to_command_sum_s += latency_s;
    snapshot_.capture_to_command_max_s = std::max(snapshot_.capture_to_command_max_s, latency_s);
    ++snapshot_.capture_to_command_count;
  }
}

}  // namespace aumer::app

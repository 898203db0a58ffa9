// The robot's engine: one control step wires hal → core → hal (telemetry → odometry and the EKF, camera →
// estimator → EKF, navigator → pose tracker → wheel references → motor board). Single-threaded, and time is
// an argument (ros2_control's read/write(time, period)): the console's engine thread on the monotonic clock,
// `aumer sim`, `console --headless --clock sim` and the tests on a simulated clock all step this one class.
// The operator's requests are plain calls made between steps (the runner queues them).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "app/config/config.h"
#include "core/control/navigator.h"
#include "core/control/pose_tracker.h"
#include "core/control/wheel_monitor.h"
#include "core/fusion/pose_filter.h"
#include "core/model/kinematics.h"
#include "core/odometry/odometry.h"
#include "core/vision/ceiling_estimator.h"
#include "core/vision/roll_check.h"
#include "hal/camera.h"
#include "hal/motor_board.h"
#include "hal/power_monitor.h"

namespace aumer::app {

struct TrackerTuning {
  double lateral_target_m = 0.0;
  double lookahead_m = 1.2;
  double tension_m = 1.524;
};

// Something the operator did or was told, for the session log and the notices (issue: a session's tuning
// must be reconstructible from its log).
struct EngineEvent {
  std::uint64_t t_us = 0;
  std::string text;
};

// A gap between two control steps this long is a stall (an event; EngineSnapshot::stalls).
inline constexpr double kStallS = 0.25;

// What the operator and the session log see after a step.

struct EngineSnapshot {
  bool shutting_down = false;  // from Engine::begin_shutdown's stop on: the braking steps and the last
  std::uint64_t now_us = 0;
  std::uint64_t steps = 0;
  control::Mode mode = control::Mode::kManual;
  control::AutoState auto_state = control::AutoState::kIdle;
  std::string reason;  // why autonomous driving is not tracking, or why Start was refused
  // Commands sent to the board.
  double cmd_v_mps = 0.0, cmd_omega_radps = 0.0;
  std::int16_t cmd_left_mradps = 0, cmd_right_mradps = 0;
  double manual_v_mps = 0.0, manual_omega_radps = 0.0;  // the operator's present request
  TrackerTuning tuning;
  std::uint8_t kc = 8, ki = 5;
  bool motors_enabled = true;
  // Localisation.
  bool pose_known = false;
  control::TrackerPose pose;  // the EKF (or dead reckoning until the first frame)
  double sigma_x_m = 0.0, sigma_heading_rad = 0.0;
  std::uint32_t filter_gated = 0;  // frames the filter's χ² gate rejected
  // Times frames that agreed with each other and not with the odometry restarted the filter (a robot lifted
  // or pushed, a wheel that slipped: PoseFilter).
  std::uint32_t relocalisations = 0;
  bool spline_valid = false;
  control::CardinalSpline spline;
  bool spline_degenerate = false;
  // Vision.
  cv::Mat frame;  // the last frame (shared, read-only)
  std::uint64_t frame_sequence = 0, frame_capture_us = 0;
  std::optional<vision::PoseEstimate> estimate;
  // The filter took the last estimate (ok, and inside its χ² gate): only then may it be shown as valid.
  bool estimate_accepted = false;
  double estimate_ms = 0.0;
  double frame_rate_hz = 0.0;
  double capture_to_command_s = 0.0;  // the last frame's capture to the wheel command it caused
  double capture_to_command_sum_s = 0.0, capture_to_command_max_s = 0.0;
  std::uint64_t capture_to_command_count = 0;
  std::uint64_t degenerate_splines = 0;     // commands whose spline ran backwards (the guard took over)
  std::uint64_t frames = 0, frames_ok = 0;  // frames estimated, and those the estimator answered
  std::uint64_t frames_taken = 0;           // of those, the ones the filter took (not gated out)
  std::uint64_t last_taken_capture_us = 0;  // capture time of the last one (0: none yet)
  std::string camera_name, camera_fault;
  // Motor board and power.
  std::optional<hal::MotorTelemetry> telemetry;
  hal::LinkState link = hal::LinkState::kClosed;
  std::string link_fault;  // while the link is not up: the last event saying why (empty once it is up)
  hal::LinkStats link_stats;
  bool board_answered = false;      // the motor board's link has been up in this session
  bool wheels_uncommanded = false;  // the wheels turned with no command in this session (WheelFollowMonitor)
  std::uint32_t link_losses = 0;    // times it went from up to silent
  hal::PowerStatus power;
  double worst_step_s = 0.0;
  // The longest time between two steps, and how many were over kStallS: a host that stalled (stopped, swapped
  // out) sent no command meanwhile; its board's watchdog braked the robot if it was longer than the watchdog.
  double longest_step_gap_s = 0.0;
  std::uint32_t stalls = 0;
  std::vector<EngineEvent> events;  // what happened since the previous snapshot was published
};

class Engine {
 public:
  Engine(const AumerConfig& config, hal::MotorBoard& board, hal::Camera& camera);

  // Opens the board (required: false with the reason, unless `board_may_come_later`: then the link reads
  // lost, an event says why, and the backend tries it again every second) and the camera (a failure is
  // reported in the snapshot and retried by the backend; tried also when the board's failure returns false,
  // so that its fault can be named with the board's); sets the watchdog, check mode and gains, enables the
  // motors (with zero speed).
  bool open(std::uint64_t now_us, std::string& error, bool board_may_come_later = false);
  // One control step at `now_us` (monotonic microseconds).
  void step(std::uint64_t now_us);
  // The end of a session, in two parts. begin_shutdown: autonomous driving stopped, every drive input
  // dropped, zero speed sent, the board's watchdog set to its shortest (50 ms) and no <S> sent after it, so
  // the board's watchdog stop brakes the wheels (PROTOCOL.md: "the wheels are braked to a stop"); the steps
  // between go on reading telemetry. shutdown: motors off (<E0>), once the wheels are at rest
  // (shutdown_may_disable) or braking took too long; called without begin_shutdown it is both at once.
  // <E0> straight after the zero let the wheels coast: a quit at 0.3 m/s rolled on 0.23 m for 2.3 s where a
  // Stop brakes in 0.04 m and 0.55 s (integrator tryout). Braking by zero references through the PI loop
  // instead was slower with the thesis' gains (Kc 2, Ki 1: 0.165 m, still turning after 3 s) than coasting
  // (review); the watchdog's brake does not depend on the gains.
  void begin_shutdown(std::uint64_t now_us);
  // True when braking has nothing more to wait for: telemetry since begin_shutdown reads both wheels at
  // rest, the motors are off or the battery is empty (the wheels coast either way), or the link is down
  // (nothing would say when they stop).
  bool shutdown_may_disable() const;
  void shutdown(std::uint64_t now_us);

  // Operator requests, applied from the next step.
  // The operator's manual request at `stamp_us`; it lapses `lease_s` later unless renewed (the console
  // renews it every UI frame), so a hung UI cannot leave the robot driving.
  // `released`: nothing is held (the console knows; a zero from a lapsed lease is no release). An input held
  // while it could not act drives again only after a release. Without it, a zero request is one.
  void set_manual(double v_mps, double omega_radps, std::uint64_t stamp_us, bool released);
  void set_manual(double v_mps, double omega_radps, std::uint64_t stamp_us) {
    set_manual(v_mps, omega_radps, stamp_us, v_mps == 0.0 && omega_radps == 0.0);
  }
  bool start_auto(std::string& reason);
  void stop_auto(const std::string& reason = "stopped by the operator");
  void set_tuning(const TrackerTuning& tuning);
  void set_gains(std::uint8_t kc, std::uint8_t ki);
  void set_motors_enabled(bool on);
  // Something the operator was told that the engine did not cause (the window lost focus, a USB device came
  // or went): an event like the engine's own, so the session log has every notice.
  void operator_notice(const std::string& text) { note(text); }

  const EngineSnapshot& snapshot() const { return snapshot_; }
  // Forgets the events already published (the runner calls it after publishing a snapshot).
  void clear_events() { snapshot_.events.clear(); }

 private:
  void on_telemetry(const hal::MotorTelemetry& telemetry);
  void on_frame(hal::CameraFrame&& frame);
  // <S> with the command in force, no faster than the line carries them: a token bucket of two frames at
  // motor_board.baud, the newest command waiting for room (send_speed_paced is called again by the next
  // step). Why: a gamepad's stick changes the command every engine step, 100 <S> a second, 1400 bytes on a
  // 9600-baud line of 960 (review), and at 1200 or 2400 baud even the periodic ones were too many
  // (integrator tryout): the surplus queued in the kernel, and a Stop reached the board seconds late.
  void send_speed_paced(std::uint64_t now_us);
  double line_credit_bytes_ = 0;
  std::uint64_t line_credit_us_ = 0;
  std::uint64_t line_bytes_charged_ = 0;  // board_.bytes_sent() as of the last charge
  bool speed_waiting_ = false;
  void command(std::uint64_t now_us, std::uint64_t caused_by_capture_us);
  void note(const std::string& text) { snapshot_.events.push_back({snapshot_.now_us, text}); }
  // The pose the tracker steers from (Feedback), and whether it is fresh enough to drive on.
  bool steering_pose(control::TrackerPose& pose) const;
  control::NavigatorInputs navigator_inputs(std::uint64_t now_us) const;

  AumerConfig config_;
  hal::MotorBoard& board_;
  hal::Camera& camera_;
  hal::PowerMonitor power_;
  vision::CeilingEstimator estimator_;
  fusion::PoseFilter filter_;
  control::Navigator navigator_;
  bool filter_started_ = false;
  std::optional<std::pair<std::int32_t, std::int32_t>> last_counts_;
  std::uint64_t last_telemetry_stamp_ = 0, last_command_us_ = 0, last_vision_capture_us_ = 0;
  odometry::OdometryGeometry geometry_;
  model::DriveGeometry drive_geometry_;    // wheel radius, half wheelbase, the motor's identified top speed
  std::uint64_t command_period_us_;        // one S frame per telemetry period (T_s)
  odometry::FusionScheme dead_reckoning_;  // encoder odometry alone: the tracking prior between frames
  odometry::Pose2 dead_reckoned_at_frame_;
  std::uint64_t previous_frame_capture_us_ = 0;
  // A camera that delivers the same picture while the wheels move is frozen (a stalled driver handing out its
  // last buffer, a recording of one still): every frame of it would be taken as a fresh pose of the place it
  // shows, and the filter put the gap down to odometry (integrator tryout: a folder of one still image, the
  // robot turned 26° on its encoders while the estimate stayed at −1.5°, "tracking"). A real sensor's noise
  // never gives two equal frames, nor the simulated camera two of different places; equal frames standing
  // still are fine, and a uniform picture (a covered lens) is the estimator's to name. The same picture since
  // the odometry moved 5 cm or turned 2° is no pose: the reason, said once an episode; empty otherwise.
  std::string frozen_camera(const cv::Mat& gray, const odometry::Pose2& odo);
  // While the filter gates the frames: how far the last one is from it, for a Start refused meanwhile.
  std::string dispute_text() const;
  cv::Size
      said_scaled_from_;  // the delivered size of scaled frames last said (camera: scaled to the config's)
  bool said_too_old_ = false;  // the last frame was older than the filter's history (said once a run of them)
  bool last_frame_gated_ = false;     // the last frame's pose was gated by the filter
  std::uint32_t gated_in_a_row_ = 0;  // gated frames since the filter last took one
  cv::Mat previous_picture_;
  odometry::Pose2 odometry_at_picture_;
  std::uint64_t same_picture_frames_ = 0;
  bool frozen_said_ = false;
  // The mount's roll against the cross tees (on_frame): the readings judged, when the last checked frame was
  // captured, whether every frame is checked until a pose (the start, a long loss, the camera back), whether
  // the last reading was near the limit, and whether the readings refuse poses (then every frame is checked
  // and none is taken).
  static constexpr std::uint64_t kRollCheckPeriodUs = 1000000;
  vision::RollCheck roll_check_;
  std::uint64_t last_roll_check_us_ = 0;
  bool roll_check_every_frame_ = true, last_roll_beyond_ = false, roll_refused_ = false;
  bool pose_long_lost_ = false;  // no pose for 5 s: the roll check has forgotten its older places once
  // The camera is back after a fault and has given no pose yet (camera_back_), and its last frame was held
  // for want of a median of the roll (camera_back_held_: the navigator names the wait as the camera's).
  bool camera_back_ = false, camera_back_held_ = false;
  bool camera_faulted_since_frame_ = false;  // a fault reported since the last frame arrived
  void configure_board();  // check mode, watchdog, gains, enable: at open and whenever the link comes back
  hal::LinkState previous_link_ = hal::LinkState::kClosed;
  bool link_lost_ = false;       // said "lost" (or "no answer"): its return is an event and a reconfigure
  std::string said_unanswered_;  // the last reason said for a board that has never answered
  // Frames without checks while the link is not up: when they began (0: none since it was), their count, and
  // when the last came.
  std::uint64_t unchecked_since_us_ = 0, last_unchecked_us_ = 0;
  std::uint32_t unchecked_count_ = 0;
  bool reconfigure_now_ = false;  // frames without checks began: say <K1> at this step
  void note_camera_fault(const std::string& fault, std::uint64_t now_us);
  std::string noted_camera_fault_;
  bool camera_fault_noted_ = false, said_battery_empty_ = false;
  std::uint64_t camera_fault_noted_us_ = 0, camera_fault_since_us_ = 0;
  void note_rejections(std::uint64_t now_us);
  void note_line_noise(std::uint64_t now_us);
  std::uint32_t noise_said_ = 0;  // malformed stretches from the board already in an event
  std::uint64_t noise_noted_us_ = 0;
  bool battery_empty() const { return snapshot_.power.known && snapshot_.power.state == 'E'; }
  std::uint32_t rejections_seen_ = 0, not_enabled_seen_ = 0, unreported_rejections_ = 0;
  protocol::Reject rejection_to_name_ = protocol::Reject::kNone;
  char rejected_id_to_name_ = 0;
  std::uint64_t rejection_noted_us_ = 0, motors_changed_us_ = 0;
  // The motors asked off while the wheels turned: braking since then (0: not), <E0> at rest
  // (finish_motors_off) or after kMotorsOffBrakeUs.
  static constexpr int kAtRestMradps =
      10;  // the board's speed at rest reads 0; a wheel still creeping, a few
  static constexpr std::uint64_t kMotorsOffBrakeUs = 1500000;
  std::uint64_t motors_off_pending_since_us_ = 0;
  bool motors_off_link_said_ = false;  // the link's loss while braking is said once
  void finish_motors_off(std::uint64_t now_us);
  bool said_manual_ignored_ = false;  // a drive input the engine cannot act on: said once, until released
  bool manual_held_through_fault_ = false;  // … and that input, still held: it drives once let go and pressed
  bool said_manual_still_held_ = false;
  bool shutting_down_ = false;  // begin_shutdown was called: every command is zero, none is sent
  double last_step_s_ = 0.0;    // how long the previous step took (a stall's cause)
  std::uint64_t shutdown_began_us_ = 0;
  control::WheelFollowMonitor wheel_monitor_;  // a blocked wheel, or gains that make the loop oscillate
  std::uint64_t last_reconfigure_us_ = 0;
  std::uint64_t manual_stamp_us_ = 0;
  bool manual_changed_ = false;  // a new request goes out at the next step, not the next period
  EngineSnapshot snapshot_;
};

}  // namespace aumer::app

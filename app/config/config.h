// The aumer configuration file (CONVENTIONS.md "Configuration file"): schema, defaults and validation.
#pragma once

#include <optional>
#include <string>

#include "core/control/drive_command.h"
#include "core/model/drive_train.h"
#include "core/vision/ceiling_estimator.h"

namespace aumer::app {

// A device named in the config, parsed once: sim, v4l2:0, v4l2:/dev/video2, file:PATH, mcap:FILE (a session
// log's images, replayed at their logged times), serial:/dev/ttyUSB0
// (a bare /dev/... path is a serial device too).
struct DeviceSource {
  enum class Kind { kSim, kV4l2, kFile, kSerial, kMcap };
  Kind kind = Kind::kSim;
  std::string target;  // what follows the scheme: a V4L2 index or path, a file, a serial device; for
                       // the simulated camera its look (empty, "clean" or "lab")
  bool is_sim() const { return kind == Kind::kSim; }
  std::string text() const;  // as it would be written in the config
  // nullopt with `error` set when `text` is none of the forms `allowed` lists.
  static std::optional<DeviceSource> parse(const std::string& text, std::initializer_list<Kind> allowed,
                                           std::string& error);
};

// What the pose tracker steers from: the filter (aumer's default), or the last frame's pose as the thesis
// did.
enum class Feedback { kFilter, kVision };
bool parse_feedback(const std::string& name, Feedback& out);
const char* to_string(Feedback feedback);

// Where frames come from (camera.source): the rendered ceiling, a V4L2 device, or a recording.
struct CameraSourceConfig {
  // sim | v4l2:INDEX | v4l2:/dev/videoN | file:PATH (a video, an image folder or one image) | mcap:FILE
  // (a session log)
  DeviceSource source;
  double rate_hz = 30.0;     // sim and file playback rate; requested from V4L2
  double latency_s = 0.033;  // sim: capture to delivery; v4l2: assumed transfer time for the capture stamp
  double exposure = -1.0;    // v4l2: driver units; < 0 leaves the driver's auto exposure
  double gain = -1.0;        // v4l2: driver units; < 0 leaves it alone
  int log_every = 1;         // the session log keeps every Nth frame (1: at the camera rate)
  bool log_png = false;      // ... as PNG (lossless: a replay sees the very frames) rather than JPEG
};

// The motor board (motor_board.port): the simulated robot's firmware over a pty, or a serial device.
struct MotorBoardConfig {
  DeviceSource port;  // sim | serial:/dev/ttyUSB0 (or just the device path)
  unsigned baud = 9600;
  bool check_mode =
      true;  // CRC-checked frames (PROTOCOL.md): on, since a noisy line otherwise applies wrong speeds
  double watchdog_s = 0.5;  // the board stops the wheels when no command arrives for this long
  // The PI wheel-speed gains sent at connection (firmware units: duty counts ×256 per mrad/s of error).
  std::uint8_t kc = 8, ki = 5;
};

// `motor_board.gains`: "aumer" is the direct synthesis for an assumed λ = 0.2 s (core/model/speed_loop.h);
// "thesis" is the listing's `movw #25,Kc` / `movw #10,Ki` (Appendix C, PI_CONTROL) in aumer's firmware
// units. The HC12 computed the error in 8-bit ATD counts of the LM2907 sensor (0–5 V for 0–16.2 kHz of the
// 512-line motor encoder: 2π·16200/33536 = 3.035 rad/s of wheel full scale, so one count is 11.9 mrad/s),
// and drove the PWM with the high byte of its 16-bit output (saturated at $7FFF, i.e. the same ÷256 as
// aumer's firmware). Hence Kc = 25/11.9 = 2.1 → 2 and Ki = 10/11.9 = 0.84 → 1: the aumer defaults are
// 4–5× stiffer. (The assumptions: an 8-bit conversion over the sensor's 5 V and the PWM period 255.)
struct GainsPreset {
  std::uint8_t kc, ki;
};
inline constexpr GainsPreset kAumerGains{8, 5}, kThesisGains{2, 1};

// The pose tracker and the navigator (§6.6, §6.2.3), and the operator's manual driving.
struct ControlConfig {
  control::Controller controller = control::Controller::kSpline;
  Feedback feedback = Feedback::kFilter;
  double speed_mps = 0.23;        // autonomous cruise speed (§7.3)
  double tension_m = 1.524;       // Cardinal-spline tangent length (60 in)
  double lookahead_m = 1.2;       // look-ahead along the desired line
  double lateral_target_m = 0.0;  // desired lateral position
  double rate_hz = 100.0;         // engine steps per second
  double manual_speed_mps = 0.2;  // arrow-key speed
  double manual_radius_m = 0.5;   // arrow-key turning radius
  double drive_lease_s = 0.5;     // manual driving stops this long after the last input event
};

// The vehicle as the engine models it (Table 4.1): what odometry and the wheel commands use, and what the
// simulated robot is built with (its true geometry then differs by the run's odometry errors).
struct VehicleConfig {
  double wheel_radius_m = 0.088;
  double half_wheelbase_m = 0.2064;
  double max_wheel_speed_radps = 2.94;  // steady wheel speed at 12 V under load (§4.3.4)
  model::DriveTrainParams drive_train() const;
};

// The live view (console --foxglove PORT): localhost only unless `open` (then every interface: anyone on the
// network may watch; nobody can command, the server takes no client input but subscriptions).
struct LiveConfig {
  bool open = false;
};

struct AumerConfig {
  vision::CameraIntrinsics camera;
  VehicleConfig vehicle;
  CameraSourceConfig camera_source;
  MotorBoardConfig motor_board;
  ControlConfig control;
  LiveConfig live;
  vision::CameraMount mount;
  vision::CeilingModel scene;
  vision::EstimatorMethod estimator_method = vision::EstimatorMethod::kDefault;
  double lookahead_m = 1.2;
  double elevation_search_deg = 10.0;
  // `estimator.min_confidence`: answers below it are no answer (PoseEstimate::confidence).
  double min_confidence = vision::EstimatorSettings{}.min_confidence;
  // The thesis methods' runner-pair step (EstimatorSettings::thesis_runner_pair_check); no config key:
  // `aumer sim --preset thesis` turns it off to run the listing as it fed the thesis robot.
  bool thesis_runner_pair_check = vision::EstimatorSettings{}.thesis_runner_pair_check;

  vision::EstimatorSettings estimator_settings() const;
};

struct ConfigResult {
  std::optional<AumerConfig> config;
  std::string error;  // names the file and the key when config is empty
};

// Parses YAML text; `origin` names the source in errors (a file path or "<string>").
ConfigResult parse_config(const std::string& yaml_text, const std::string& origin);
// Reads and parses a file. An empty path gives the built-in defaults (the thesis rig).
ConfigResult load_config(const std::string& path);

// The corridor is the thesis rig's, 2 m wide (the simulated scene's walls at x = ±1 m).
constexpr double kHalfCorridorM = 1.0;
// Why a lateral position puts the robot's wheels at a wall of that corridor (empty when it does not), naming
// the position as `name`. The config's control.lateral_target_m is held to it as it loads.
std::string lateral_at_the_wall(const AumerConfig& config, const std::string& name, double value_m);
// The largest vehicle.wheel_radius_m a config takes.
inline constexpr double kLargestWheelRadiusM = 1.0;

// The longest the engine goes between two speed commands while nothing changes: one each telemetry period
// (protocol::kDefaultTelemetryMs, the Engine's command_period_us_), sent at the first control step after it
// (EngineRunner's period, 1e6 / control.rate_hz µs): 70 ms at 100 Hz, 200 ms at 5 Hz. Camera poses and drive
// changes add commands in between, never fewer.
double longest_command_gap_s(const AumerConfig& config);

// The drive train's top speed in this config: vehicle.max_wheel_speed_radps × vehicle.wheel_radius_m
// (§4.3.4).
double top_speed_mps(const AumerConfig& config);
// Why a speed is above that top speed (empty when it is not), naming the speed as `name` and the config as
// `config_path`: the engine caps every wheel command at it, so a run asked to go faster drives at the top
// speed while reporting the speed asked. The config's own control speeds are held to it as it loads.
std::string speed_above_top(const AumerConfig& config, const std::string& config_path,
                            const std::string& name, double speed_mps);

}  // namespace aumer::app

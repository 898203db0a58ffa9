// The aumer configuration file (CONVENTIONS.md "Configuration file"): schema, defaults and validation.
#pragma once

#include <optional>
#include <string>

#include "core/vision/ceiling_estimator.h"

namespace aumer::app {

// Where frames come from (camera.source): the rendered ceiling, a V4L2 device, or a recording.
struct CameraSourceConfig {
  std::string source = "sim";  // sim | v4l2:INDEX | v4l2:/dev/videoN | file:PATH (a video or an image folder)
  double rate_hz = 30.0;       // sim and file playback rate; requested from V4L2
  double latency_s = 0.033;    // sim: capture to delivery; v4l2: assumed transfer time for the capture stamp
  double exposure = -1.0;      // v4l2: driver units; < 0 leaves the driver's auto exposure
  double gain = -1.0;          // v4l2: driver units; < 0 leaves it alone
};

// The motor board (motor_board.port): the simulated robot's firmware over a pty, or a serial device.
struct MotorBoardConfig {
  std::string port = "sim";  // sim | a serial device such as /dev/ttyUSB0
  unsigned baud = 9600;
  bool check_mode =
      true;  // CRC-checked frames (PROTOCOL.md): on, since a noisy line otherwise applies wrong speeds
  double watchdog_s = 0.5;  // the board stops the wheels when no command arrives for this long
};

// The pose tracker and the navigator (§6.6, §6.2.3), and the operator's manual driving.
struct ControlConfig {
  std::string controller = "spline";  // spline | pure-pursuit
  double speed_mps = 0.23;            // autonomous cruise speed (§7.3)
  double tension_m = 1.524;           // Cardinal-spline tangent length (60 in)
  double lookahead_m = 1.2;           // look-ahead along the desired line
  double lateral_target_m = 0.0;      // desired lateral position
  double rate_hz = 100.0;             // engine steps per second
  double manual_speed_mps = 0.2;      // arrow-key speed
  double manual_radius_m = 0.5;       // arrow-key turning radius
  double drive_lease_s = 0.5;         // manual driving stops this long after the last input event
};

struct AumerConfig {
  vision::CameraIntrinsics camera;
  CameraSourceConfig camera_source;
  MotorBoardConfig motor_board;
  ControlConfig control;
  vision::CameraMount mount;
  vision::CeilingModel scene;
  std::string estimator_method = "default";
  double lookahead_m = 1.2;
  double elevation_search_deg = 10.0;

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

}  // namespace aumer::app

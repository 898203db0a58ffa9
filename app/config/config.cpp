// Configuration loading with a closed schema: every key known, typed and range-checked; see config.h.
#include "app/config/config.h"

#include <yaml-cpp/yaml.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iterator>
#include <map>
#include <sstream>

#include "app/cli/input_file.h"
#include "core/sim/ceiling_renderer.h"
#include "firmware/protocol.h"

namespace aumer::app {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
// A speed equal to the top speed up to rounding is the top speed (0.088 × 1.5 is 0.13200000000000001).
constexpr double kTopSpeedSlackMps = 1e-9;

struct ConfigFailure {
  std::string message;
};

// One section's keys: name → reader of that node. Unknown keys are errors.
using KeyReader = std::function<void(const YAML::Node&, const std::string& key)>;

double read_number(const YAML::Node& node, const std::string& key, double min, double max) {
  if (!node.IsScalar()) throw ConfigFailure{"'" + key + "' must be a number"};
  // A quoted scalar is text in YAML ("320" is a string): a wrong type, as CONVENTIONS.md says, not a number
  // read through it. yaml-cpp tags quoted scalars "!", plain ones "?".
  if (node.Tag() == "!")
    throw ConfigFailure{"'" + key + "' must be a number, not the quoted text \"" + node.Scalar() + "\""};
  double value;
  try {
    value = node.as<double>();
  } catch (const YAML::Exception&) {
    throw ConfigFailure{"'" + key + "' must be a number, not '" + node.Scalar() + "'"};
  }
  if (!std::isfinite(value))
    throw ConfigFailure{"'" + key + "' must be a finite number, not '" + node.Scalar() + "'"};
  if (value < min || value > max) {
    std::ostringstream text;
    text << "'" << key << "' = " << node.Scalar() << " is out of range [" << min << ", " << max << "]";
    throw ConfigFailure{text.str()};
  }
  return value;
}

int read_integer(const YAML::Node& node, const std::string& key, int min, int max) {
  const double value = read_number(node, key, min, max);
  if (value != std::floor(value)) throw ConfigFailure{"'" + key + "' must be a whole number"};
  return static_cast<int>(value);
}

std::vector<double> read_list(const YAML::Node& node, const std::string& key, size_t min_size,
                              size_t max_size, double min, double max) {
  if (!node.IsSequence()) throw ConfigFailure{"'" + key + "' must be a list of numbers"};
  if (node.size() < min_size || node.size() > max_size) {
    std::ostringstream text;
    text << "'" << key << "' must have " << min_size;
    if (max_size != min_size) text << " to " << max_size;
    text << " numbers, not " << node.size();
    throw ConfigFailure{text.str()};
  }
  std::vector<double> values;
  for (size_t i = 0; i < node.size(); ++i)
    values.push_back(read_number(node[i], key + "[" + std::to_string(i) + "]", min, max));
  return values;
}

std::string read_string(const YAML::Node& node, const std::string& key) {
  if (!node.IsScalar()) throw ConfigFailure{"'" + key + "' must be a text value"};
  if (node.Scalar().empty()) throw ConfigFailure{"'" + key + "' must not be empty"};
  return node.Scalar();
}

bool read_bool(const YAML::Node& node, const std::string& key) {
  const std::string text = node.IsScalar() ? node.Scalar() : "";
  if (text == "true") return true;
  if (text == "false") return false;
  throw ConfigFailure{"'" + key + "' must be true or false"};
}

void read_section(const YAML::Node& root, const std::string& section,
                  const std::map<std::string, KeyReader>& keys) {
  const YAML::Node node = root[section];
  if (!node || node.IsNull()) return;
  if (!node.IsMap()) throw ConfigFailure{"section '" + section + "' must be a mapping of keys"};
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    const auto reader = keys.find(key);
    if (reader == keys.end()) {
      std::string known;
      for (const auto& [name, unused] : keys)
        known += (known.empty() ? "" : ", ") + name;
      throw ConfigFailure{"unknown key '" + section + "." + key + "' (known: " + known + ")"};
    }
    reader->second(entry.second, section + "." + key);
  }
}

// yaml-cpp keeps every pair of a mapping with a repeated key, and a lookup finds the first: a repeated key
// would silently lose one of its values. Every mapping, at every depth, must name each key once.
void check_unique_keys(const YAML::Node& node) {
  if (node.IsSequence()) {
    for (const auto& item : node)
      check_unique_keys(item);
    return;
  }
  if (!node.IsMap()) return;
  std::map<std::string, int> seen;  // key → line (1-based)
  for (const auto& entry : node) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : "";
    const int line = entry.first.Mark().line + 1;
    if (const auto first = seen.find(key); first != seen.end())
      throw ConfigFailure{"line " + std::to_string(line) + ": key '" + key + "' repeats the one on line " +
                          std::to_string(first->second)};
    seen.emplace(key, line);
    check_unique_keys(entry.second);
  }
}

AumerConfig parse(const YAML::Node& root) {
  AumerConfig config;
  check_unique_keys(root);
  if (!root || root.IsNull()) return config;
  if (!root.IsMap()) throw ConfigFailure{"the file must be a mapping of sections"};
  static const std::vector<std::string> kSections = {"camera",      "mount",   "scene",   "estimator",
                                                     "motor_board", "control", "vehicle", "live"};
  for (const auto& entry : root) {
    const std::string name = entry.first.as<std::string>();
    if (std::find(kSections.begin(), kSections.end(), name) == kSections.end())
      throw ConfigFailure{"unknown section '" + name +
                          "' (known: camera, mount, scene, estimator, motor_board, control, vehicle, live)"};
  }
  auto& camera = config.camera;
  auto& source = config.camera_source;
  read_section(root, "camera",
               {{"source",
                 [&](auto& n, auto& k) {
                   std::string why;
                   const auto parsed =
                       DeviceSource::parse(read_string(n, k),
                                           {DeviceSource::Kind::kSim, DeviceSource::Kind::kV4l2,
                                            DeviceSource::Kind::kFile, DeviceSource::Kind::kMcap},
                                           why);
                   if (!parsed) throw ConfigFailure{"'" + k + "' " + why};
                   // The simulated camera's look: sim (a corridor, a real webcam's noise and lights),
                   // sim:clean (even light, no sensor effects) or sim:lab (the thesis' lab, also clean).
                   if (parsed->is_sim() && !parsed->target.empty() && !sim::camera_look(parsed->target))
                     throw ConfigFailure{"'" + k + "' must be sim, sim:clean or sim:lab for the simulated " +
                                         "camera, not '" + parsed->text() + "'"};
                   source.source = *parsed;
                 }},
                {"rate_hz", [&](auto& n, auto& k) { source.rate_hz = read_number(n, k, 0.1, 240); }},
                {"log_every", [&](auto& n, auto& k) { source.log_every = read_integer(n, k, 1, 1000); }},
                {"log_png", [&](auto& n, auto& k) { source.log_png = read_bool(n, k); }},
                {"latency_s", [&](auto& n, auto& k) { source.latency_s = read_number(n, k, 0.0, 5.0); }},
                {"exposure", [&](auto& n, auto& k) { source.exposure = read_number(n, k, -1, 1e6); }},
                {"gain", [&](auto& n, auto& k) { source.gain = read_number(n, k, -1, 1e6); }},
                {"width", [&](auto& n, auto& k) { camera.width = read_integer(n, k, 16, 8192); }},
                {"height", [&](auto& n, auto& k) { camera.height = read_integer(n, k, 16, 8192); }},
                {"fx", [&](auto& n, auto& k) { camera.fx = read_number(n, k, 1.0, 1e5); }},
                {"fy", [&](auto& n, auto& k) { camera.fy = read_number(n, k, 1.0, 1e5); }},
                {"cx", [&](auto& n, auto& k) { camera.cx = read_number(n, k, -1e4, 1e4); }},
                {"cy", [&](auto& n, auto& k) { camera.cy = read_number(n, k, -1e4, 1e4); }},
                {"distortion", [&](auto& n, auto& k) {
                   const auto values = read_list(n, k, 4, 5, -100.0, 100.0);
                   camera.distortion = {0, 0, 0, 0, 0};
                   std::copy(values.begin(), values.end(), camera.distortion.begin());
                 }}});
  if (camera.cx < 0 || camera.cx > camera.width - 1 || camera.cy < 0 || camera.cy > camera.height - 1) {
    // Named with the values and the likely cause (integrator tryout: a 640x480 calibration pasted into a
    // 320x240 config said only "must lie inside").
    char text[224];
    std::snprintf(text, sizeof text,
                  "'camera.cx'/'camera.cy' (%g, %g) must lie inside the %dx%d image (a calibration made at "
                  "another size? aumer calibrate --scale-to %dx%d)",
                  camera.cx, camera.cy, camera.width, camera.height, camera.width, camera.height);
    throw ConfigFailure{text};
  }
  auto& mount = config.mount;
  read_section(
      root, "mount",
      {{"position_m",
        [&](auto& n, auto& k) {
          const auto p = read_list(n, k, 3, 3, -5.0, 5.0);
          mount.position_m = {p[0], p[1], p[2]};
        }},
       {"pan_deg", [&](auto& n, auto& k) { mount.pan_rad = read_number(n, k, -180, 180) * kDegToRad; }},
       {"elevation_deg",
        [&](auto& n, auto& k) { mount.elevation_rad = read_number(n, k, 1.0, 89.0) * kDegToRad; }},
       // ±20°: a bracket further off level is mounted wrong (the estimator's tests roll the camera by up to
       // 3°).
       {"roll_deg", [&](auto& n, auto& k) { mount.roll_rad = read_number(n, k, -20, 20) * kDegToRad; }}});
  auto& scene = config.scene;
  read_section(
      root, "scene",
      {{"runner_spacing_m", [&](auto& n, auto& k) { scene.runner_spacing_m = read_number(n, k, 0.05, 20); }},
       {"ceiling_above_camera_m",
        [&](auto& n, auto& k) { scene.ceiling_above_camera_m = read_number(n, k, 0.2, 50); }},
       {"ceiling_tolerance",
        [&](auto& n, auto& k) { scene.ceiling_tolerance = read_number(n, k, 0.01, 0.9); }},
       {"max_runner_width_m",
        [&](auto& n, auto& k) { scene.max_runner_width_m = read_number(n, k, 0.001, 0.5); }},
       {"cross_tee_spacing_m",
        [&](auto& n, auto& k) { scene.cross_tee_spacing_m = read_number(n, k, 0.0, 5.0); }}});
  read_section(
      root, "estimator",
      {{"method",
        [&](auto& n, auto& k) {
          const auto method = n.IsScalar() ? vision::parse_estimator_method(n.Scalar()) : std::nullopt;
          if (!method) throw ConfigFailure{"'" + k + "' must be 'default', 'thesis' or 'thesis-chapter'"};
          config.estimator_method = *method;
        }},
       {"lookahead_m", [&](auto& n, auto& k) { config.lookahead_m = read_number(n, k, 0.05, 20); }},
       {"elevation_search_deg",
        [&](auto& n, auto& k) { config.elevation_search_deg = read_number(n, k, 0.5, 45); }},
       {"min_confidence", [&](auto& n, auto& k) { config.min_confidence = read_number(n, k, 0.0, 1.0); }}});
  auto& board = config.motor_board;
  read_section(root, "motor_board",
               {{"port",
                 [&](auto& n, auto& k) {
                   std::string why;
                   const auto parsed = DeviceSource::parse(
                       read_string(n, k), {DeviceSource::Kind::kSim, DeviceSource::Kind::kSerial}, why);
                   if (!parsed) throw ConfigFailure{"'" + k + "' " + why};
                   if (parsed->is_sim() && !parsed->target.empty())
                     throw ConfigFailure{"'" + k + "' must be sim for the simulated board, not '" +
                                         parsed->text() + "'"};
                   board.port = *parsed;
                 }},
                {"baud",
                 [&](auto& n, auto& k) {
                   const int baud = read_integer(n, k, 1200, 230400);
                   if (!protocol::is_standard_baud(baud))
                     throw ConfigFailure{"'" + k + "' must be a standard rate (1200 … 230400)"};
                   board.baud = static_cast<unsigned>(baud);
                 }},
                {"check_mode", [&](auto& n, auto& k) { board.check_mode = read_bool(n, k); }},
                // The board's range (PROTOCOL.md: 50–5000 ms); beyond it the board refuses <W> and keeps its
                // old watchdog (tryout: 8 s was taken here and refused there, without a word).
                {"watchdog_s",
                 [&](auto& n, auto& k) {
                   board.watchdog_s =
                       read_number(n, k, protocol::kMinWatchdogMs * 1e-3, protocol::kMaxWatchdogMs * 1e-3);
                 }},
                {"gains", [&](auto& n, auto& k) {
                   // aumer | thesis | [Kc, Ki] in the firmware's integer units (config.h).
                   if (n.IsSequence()) {
                     const auto values = read_list(n, k, 2, 2, 0, 255);
                     for (const double v : values)
                       if (v != std::floor(v)) throw ConfigFailure{"'" + k + "' gains must be integers"};
                     if (values[0] == 0 && values[1] == 0)
                       throw ConfigFailure{"'" + k +
                                           "' [0, 0]: the speed loop's output would always be zero and "
                                           "nothing would drive"};
                     board.kc = static_cast<std::uint8_t>(values[0]);
                     board.ki = static_cast<std::uint8_t>(values[1]);
                     return;
                   }
                   const std::string name = read_string(n, k);
                   if (name != "aumer" && name != "thesis")
                     throw ConfigFailure{"'" + k + "' must be aumer, thesis or [Kc, Ki]"};
                   const GainsPreset g = name == "thesis" ? kThesisGains : kAumerGains;
                   board.kc = g.kc;
                   board.ki = g.ki;
                 }}});
  auto& vehicle = config.vehicle;
  read_section(
      root, "vehicle",
      {{"wheel_radius_m",
        [&](auto& n, auto& k) { vehicle.wheel_radius_m = read_number(n, k, 0.01, kLargestWheelRadiusM); }},
       {"half_wheelbase_m",
        // Under half the 2 m corridor's width, which the wheels must fit (review: 1.5 m was refused as
        // "control.lateral_target_m 0 … within ±-0.500 m", a key never set).
        [&](auto& n, auto& k) { vehicle.half_wheelbase_m = read_number(n, k, 0.02, 0.9); }},
       // At most the board's largest speed reference, the gearmotor's unloaded speed (protocol.h, Table 4.3):
       // the board refuses more, so the host caps its commands there (integrator tryout: at 5 rad/s the
       // summary said 0.23 m/s and the robot drove 0.11 m/s, and at 10 it never moved, as the simulated drive
       // train's friction, identified from this speed, was then beyond the motor's free speed).
       {"max_wheel_speed_radps", [&](auto& n, auto& k) {
          const double limit_radps = protocol::kMaxSpeedRefMradps * 1e-3;
          const double value = read_number(n, k, 0.1, 100.0);
          if (value > limit_radps) {
            char text[320];
            std::snprintf(
                text, sizeof text,
                "'%s' %.10g rad/s is above the motor board's largest speed reference, %.2f rad/s (the "
                "gearmotor's unloaded speed, PROTOCOL.md): the wheels cannot be commanded faster",
                k.c_str(), value, limit_radps);
            throw ConfigFailure{text};
          }
          vehicle.max_wheel_speed_radps = value;
        }}});
  auto& control = config.control;
  bool speed_set = false, manual_speed_set = false;
  read_section(
      root, "control",
      {{"controller",
        [&](auto& n, auto& k) {
          if (!control::parse_controller(read_string(n, k), control.controller))
            throw ConfigFailure{"'" + k + "' must be spline, pure-pursuit or thesis-spline"};
        }},
       {"feedback",
        [&](auto& n, auto& k) {
          if (!parse_feedback(read_string(n, k), control.feedback))
            throw ConfigFailure{"'" + k + "' must be ekf or vision"};
        }},
       {"speed_mps",
        [&](auto& n, auto& k) {
          control.speed_mps = read_number(n, k, 0.01, 1.0);
          speed_set = true;
        }},
       {"tension_m", [&](auto& n, auto& k) { control.tension_m = read_number(n, k, 0.05, 10); }},
       {"lookahead_m", [&](auto& n, auto& k) { control.lookahead_m = read_number(n, k, 0.1, 10); }},
       {"lateral_target_m", [&](auto& n, auto& k) { control.lateral_target_m = read_number(n, k, -5, 5); }},
       {"rate_hz", [&](auto& n, auto& k) { control.rate_hz = read_number(n, k, 5, 1000); }},
       {"manual_speed_mps",
        [&](auto& n, auto& k) {
          control.manual_speed_mps = read_number(n, k, 0.01, 1.0);
          manual_speed_set = true;
        }},
       {"manual_radius_m", [&](auto& n, auto& k) { control.manual_radius_m = read_number(n, k, 0.05, 20); }},
       {"drive_lease_s", [&](auto& n, auto& k) { control.drive_lease_s = read_number(n, k, 0.1, 2.0); }}});
  read_section(root, "live", {{"open", [&](auto& n, auto& k) { config.live.open = read_bool(n, k); }}});
  // Across keys: a cruise speed above the drive train's top speed (§4.3.4) was taken and silently capped at
  // it (operator tryout: speed_mps 0.8 drove at 0.259), as `aumer sim --speed` refuses it.
  const double top_mps = top_speed_mps(config);
  struct Speed {
    const char* key;
    double value;
    bool set;  // in the file, or its default (a config that slows the vehicle must say the speed too)
  };
  for (const Speed& speed :
       {Speed{"control.speed_mps", config.control.speed_mps, speed_set},
        Speed{"control.manual_speed_mps", config.control.manual_speed_mps, manual_speed_set}})
    if (speed.value > top_mps + kTopSpeedSlackMps) {
      char text[260];
      std::snprintf(text, sizeof text,
                    "%s %.3g%s is above the drive train's top speed, %.3f m/s (vehicle.max_wheel_speed_radps "
                    "× vehicle.wheel_radius_m, §4.3.4)",
                    speed.key, speed.value, speed.set ? "" : " (its default)", top_mps);
      throw ConfigFailure{text};
    }
  // A line too slow for the board's telemetry, a set every 66 ms (integrator tryout: at 4800 with checks the
  // board refused <K1> for its period and the host blamed a board without checks; at 1200 and 2400 baud the
  // host's commands had queued too, which the engine now paces to the line: Engine::send_speed_paced).
  {
    const MotorBoardConfig& line = config.motor_board;
    const double bytes_per_s = line.baud / double(protocol::kBitsPerByte);
    const double telemetry_ms = protocol::telemetry_set_bytes(line.check_mode) * 1000.0 / bytes_per_s;
    char text[400] = "";
    if (telemetry_ms > protocol::kDefaultTelemetryMs)
      std::snprintf(
          text, sizeof text,
          "motor_board.baud %u cannot carry the board's %s telemetry: a set takes %.0f ms on it, more "
          "than its %u ms period; 9600 baud or faster%s",
          line.baud, line.check_mode ? "checked" : "unchecked", telemetry_ms,
          unsigned(protocol::kDefaultTelemetryMs),
          line.check_mode &&
                  protocol::telemetry_set_bytes(false) * 1000.0 / bytes_per_s <= protocol::kDefaultTelemetryMs
              ? ", or motor_board.check_mode: false"
              : "");
    if (text[0]) throw ConfigFailure{text};
  }
  // A watchdog shorter than two of the engine's longest gaps between commands brakes the wheels between
  // them (integrator tryout: watchdog_s 0.1 at control.rate_hz 5 crept 0.13 m in 5 s, and the wheel monitor
  // blamed the encoders); two, so that one late step does not brake. The gap is the telemetry period's, at
  // the first step after it (review: a bound on the step alone let 0.05 s through at 100 Hz, which stopped
  // every run after 0.07 m).
  {
    const double gap_s = longest_command_gap_s(config);
    if (config.motor_board.watchdog_s < 2 * gap_s - 1e-9) {
      // A faster loop helps only down to the telemetry period: steps at most half the watchdog less it.
      const double largest_step_s = config.motor_board.watchdog_s / 2 - protocol::kDefaultTelemetryMs * 1e-3;
      char faster[96] = "";
      if (largest_step_s > 1e-6 && std::ceil(1 / largest_step_s) > config.control.rate_hz)
        std::snprintf(faster, sizeof faster, ", or 'control.rate_hz' %.0f or more",
                      std::ceil(1 / largest_step_s));
      char text[480];
      std::snprintf(text, sizeof text,
                    "'motor_board.watchdog_s' %g s is shorter than two of the engine's longest gaps between "
                    "commands, %.3g s at 'control.rate_hz' %g (a command every %u ms, at the first control "
                    "step after): the board would brake the wheels between commands; a watchdog of at least "
                    "%.3g s%s",
                    config.motor_board.watchdog_s, 2 * gap_s, config.control.rate_hz,
                    unsigned(protocol::kDefaultTelemetryMs), 2 * gap_s, faster);
      throw ConfigFailure{text};
    }
  }
  // A lateral target the wheels cannot reach without touching a wall: `aumer sim` refused it, while the
  // console drove towards it (integrator tryout: 3 m turned the robot until the ±20° view stop, 1 m put its
  // centre on the wall line without a word).
  if (const std::string wall =
          lateral_at_the_wall(config, "control.lateral_target_m", config.control.lateral_target_m);
      !wall.empty())
    throw ConfigFailure{wall};
  return config;
}

}  // namespace

double longest_command_gap_s(const AumerConfig& config) {
  // In whole microseconds, as the runner steps and the engine counts.
  const auto step_us = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(1e6 / config.control.rate_hz));
  const std::uint64_t telemetry_us = protocol::kDefaultTelemetryMs * 1000u;
  const std::uint64_t steps = (telemetry_us + step_us - 1) / step_us;
  return double(std::max<std::uint64_t>(1, steps) * step_us) * 1e-6;
}

double top_speed_mps(const AumerConfig& config) {
  return config.vehicle.max_wheel_speed_radps * config.vehicle.wheel_radius_m;
}

std::string speed_above_top(const AumerConfig& config, const std::string& config_path,
                            const std::string& name, double speed_mps) {
  if (speed_mps <= top_speed_mps(config) + kTopSpeedSlackMps) return {};
  char text[400];
  std::snprintf(text, sizeof text,
                "%s %g m/s is above the top speed of the drive train in %s, %.4g m/s "
                "(vehicle.max_wheel_speed_radps %g × vehicle.wheel_radius_m %g, §4.3.4): the wheels would "
                "be capped at it",
                name.c_str(), speed_mps, config_path.empty() ? "the built-in config" : config_path.c_str(),
                top_speed_mps(config), config.vehicle.max_wheel_speed_radps, config.vehicle.wheel_radius_m);
  return text;
}

std::string lateral_at_the_wall(const AumerConfig& config, const std::string& name, double value_m) {
  const double half_wheelbase_m = config.vehicle.drive_train().half_wheelbase_m;
  const double reach_m = kHalfCorridorM - half_wheelbase_m;
  if (std::abs(value_m) < reach_m) return {};
  char text[300];
  std::snprintf(text, sizeof text,
                "%s %g puts the wheels at the wall of the 2 m corridor (half-wheelbase %.3f m): it must be "
                "within ±%.3f m",
                name.c_str(), value_m, half_wheelbase_m, reach_m);
  return text;
}

model::DriveTrainParams VehicleConfig::drive_train() const {
  model::DriveTrainParams drive;
  drive.wheel_radius_m = wheel_radius_m;
  drive.half_wheelbase_m = half_wheelbase_m;
  drive.identified_max_speed_radps = max_wheel_speed_radps;
  return drive;
}

std::string DeviceSource::text() const {
  switch (kind) {
    case Kind::kSim:
      return target.empty() ? "sim" : "sim:" + target;
    case Kind::kV4l2:
      return "v4l2:" + target;
    case Kind::kFile:
      return "file:" + target;
    case Kind::kSerial:
      return "serial:" + target;
    case Kind::kMcap:
      return "mcap:" + target;
  }
  return "sim";
}

std::optional<DeviceSource> DeviceSource::parse(const std::string& text, std::initializer_list<Kind> allowed,
                                                std::string& error) {
  static const std::pair<const char*, Kind> kSchemes[] = {
      {"v4l2:", Kind::kV4l2}, {"file:", Kind::kFile}, {"serial:", Kind::kSerial}, {"mcap:", Kind::kMcap}};
  std::optional<DeviceSource> parsed;
  if (text == "sim") parsed = DeviceSource{};
  if (text.rfind("sim:", 0) == 0) parsed = DeviceSource{Kind::kSim, text.substr(4)};
  for (const auto& [scheme, kind] : kSchemes)
    if (text.rfind(scheme, 0) == 0) parsed = DeviceSource{kind, text.substr(std::strlen(scheme))};
  if (!parsed && text.rfind("/", 0) == 0) parsed = DeviceSource{Kind::kSerial, text};
  std::string forms;
  for (const Kind kind : allowed)
    forms += std::string(forms.empty() ? "" : ", ") +
             (kind == Kind::kSim    ? "sim"
              : kind == Kind::kV4l2 ? "v4l2:INDEX or v4l2:/dev/videoN"
              : kind == Kind::kFile ? "file:PATH"
              : kind == Kind::kMcap ? "mcap:FILE"
                                    : "serial:/dev/ttyUSB0 (or the device path)");
  if (!parsed || std::find(allowed.begin(), allowed.end(), parsed->kind) == allowed.end()) {
    error = "must be " + forms + ", not '" + text + "'";
    return std::nullopt;
  }
  if (!parsed->is_sim() && parsed->target.empty()) {
    error = "names no device or file after the colon ('" + text + "')";
    return std::nullopt;
  }
  // v4l2:INDEX is a camera's number, 0 or more; anything else must be a device path (tryout: v4l2:-1 was
  // taken and failed only when the console opened it).
  if (parsed->kind == Kind::kV4l2 && parsed->target[0] != '/' &&
      (parsed->target.size() > 3 || !std::all_of(parsed->target.begin(), parsed->target.end(),
                                                 [](char c) { return c >= '0' && c <= '9'; }))) {
    error = "must be v4l2:INDEX (0 to 999) or v4l2:/dev/videoN, not '" + text + "'";
    return std::nullopt;
  }
  return parsed;
}

bool parse_feedback(const std::string& name, Feedback& out) {
  if (name == "ekf")
    out = Feedback::kFilter;
  else if (name == "vision")
    out = Feedback::kVision;
  else
    return false;
  return true;
}

const char* to_string(Feedback feedback) {
  return feedback == Feedback::kVision ? "vision" : "ekf";
}

vision::EstimatorSettings AumerConfig::estimator_settings() const {
  vision::EstimatorSettings settings;
  settings.camera = camera;
  settings.mount = mount;
  settings.ceiling = scene;
  settings.lookahead_m = lookahead_m;
  settings.elevation_search_rad = elevation_search_deg * kDegToRad;
  settings.min_confidence = min_confidence;
  settings.thesis_runner_pair_check = thesis_runner_pair_check;
  return settings;
}

ConfigResult parse_config(const std::string& yaml_text, const std::string& origin) {
  ConfigResult result;
  try {
    // YAML::Load reads the first document only: a config concatenated with a file that starts with `---`
    // lost the second part, typos and all, and `---` twice at the top lost everything (integrator tryout).
    // Empty documents add nothing; more than one with content is refused. Not with YAML::LoadAll: on
    // yaml-cpp 0.7 it never returns on input such as "," (jbeder/yaml-cpp#1040), adding empty documents
    // until memory runs out (review, and the config fuzzer in seconds). The text is split at its document
    // markers instead, lines that begin with `---` or `...` followed by a space or the line's end (markers
    // cannot occur inside a document's content at the start of a line), and each piece loaded on its own.
    struct Piece {
      std::string text;
      int first_line;
    };
    std::vector<Piece> pieces{{"", 1}};
    int line_number = 0;
    for (std::size_t at = 0; at < yaml_text.size();) {
      const std::size_t end = std::min(yaml_text.find('\n', at), yaml_text.size());
      const std::string line = yaml_text.substr(at, end - at) + "\n";
      at = end + 1;
      ++line_number;
      auto is_marker = [&](const char* marker) {
        return line.compare(0, 3, marker) == 0 && std::strchr(" \t\r\n", line[3]) != nullptr;
      };
      if (is_marker("---")) pieces.push_back({"", line_number});
      pieces.back().text += line;
      if (is_marker("...")) pieces.push_back({"", line_number + 1});
    }
    // Directives (%YAML) and comments belong to the document after them.
    auto only_directives = [](const std::string& text) {
      std::istringstream lines(text);
      for (std::string line; std::getline(lines, line);) {
        const std::size_t first = line.find_first_not_of(" \t\r");
        if (first != std::string::npos && line[first] != '%' && line[first] != '#') return false;
      }
      return true;
    };
    std::vector<std::pair<YAML::Node, int>> documents;  // with the line each begins at
    std::string carried;
    for (const Piece& piece : pieces) {
      if (only_directives(piece.text)) {  // (a piece after a marker begins with it, so is none)
        carried += piece.text;
        continue;
      }
      // Padded to the piece's place in the file, so that yaml-cpp's error marks name the file's lines.
      const long carried_lines = std::count(carried.begin(), carried.end(), '\n');
      const YAML::Node node = YAML::Load(
          std::string(std::max(0L, piece.first_line - 1 - carried_lines), '\n') + carried + piece.text);
      carried.clear();
      if (!node.IsNull()) documents.emplace_back(node, piece.first_line);
    }
    if (documents.size() > 1) {
      throw ConfigFailure{
          "holds " + std::to_string(documents.size()) +
          " YAML documents with content (separated by --- or ...; the second begins at line " +
          std::to_string(documents[1].second) + "): a configuration is one document"};
    }
    result.config = parse(documents.empty() ? YAML::Node() : documents[0].first);
  } catch (const ConfigFailure& failure) {
    result.error = origin + ": " + failure.message;
  } catch (const YAML::Exception& e) {
    result.error = origin + ": not valid YAML: " + e.what();
    // yaml-cpp's word for a tab in the indentation is "illegal map value" (integrator tryout). Only a tab in
    // a line's indentation is named: in a comment or a quoted string a tab is valid YAML (review).
    long line = 1;
    for (std::size_t at = 0; at < yaml_text.size(); ++line) {
      const std::size_t end = std::min(yaml_text.find('\n', at), yaml_text.size());
      const std::size_t first = yaml_text.find_first_not_of(" \t", at);
      if (first != std::string::npos && first > at && first < end && yaml_text.find('\t', at) < first) {
        result.error +=
            " (line " + std::to_string(line) + " is indented with a tab: YAML indents with spaces)";
        break;
      }
      at = end + 1;
    }
  }
  return result;
}

ConfigResult load_config(const std::string& path) {
  if (path.empty()) return {AumerConfig{}, ""};
  std::string text, error;
  if (!read_input_file(path, kMaxTextFileBytes, text, error))
    return {std::nullopt, error + " (the configuration file)"};
  ConfigResult result = parse_config(text, path);
  // A relative path in the file is relative to the file's folder, not to where aumer was started (integrator
  // tryout: `file:still/` worked from the config's folder and failed from any other, as a service would).
  if (result.config) {
    const std::filesystem::path folder = std::filesystem::path(path).parent_path();
    for (DeviceSource* source : {&result.config->camera_source.source, &result.config->motor_board.port}) {
      const bool path_kind = source->kind == DeviceSource::Kind::kFile ||
                             source->kind == DeviceSource::Kind::kMcap ||
                             source->kind == DeviceSource::Kind::kSerial;
      if (path_kind && std::filesystem::path(source->target).is_relative())
        source->target = (folder / source->target).string();
    }
  }
  return result;
}

}  // namespace aumer::app

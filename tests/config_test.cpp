// Configuration schema: defaults, the shipped file, and errors that name the key and the file.
#include <gtest/gtest.h>

#include <cctype>

#include <filesystem>
#include <fstream>

#include <cmath>

#include "app/config/config.h"
#include "core/sim/ceiling_renderer.h"

namespace aumer::app {
namespace {

TEST(Config, EmptyDocumentGivesTheThesisRig) {
  const ConfigResult result = parse_config("", "empty.yaml");
  ASSERT_TRUE(result.config) << result.error;
  const AumerConfig& c = *result.config;
  EXPECT_EQ(c.camera.width, 320);
  EXPECT_DOUBLE_EQ(c.camera.fx, 400.35);
  EXPECT_DOUBLE_EQ(c.camera.cx, 181.35);
  EXPECT_DOUBLE_EQ(c.scene.runner_spacing_m, 0.91);
  EXPECT_DOUBLE_EQ(c.scene.ceiling_above_camera_m, 2.006);
  EXPECT_NEAR(c.mount.elevation_rad * 180 / M_PI, 27.9, 1e-3);
}

TEST(Config, ShippedFileDocumentsTheDefaults) {
  const ConfigResult shipped = load_config(AUMER_SOURCE_DIR "/assets/config/aumer.yaml");
  ASSERT_TRUE(shipped.config) << shipped.error;
  const AumerConfig defaults;
  EXPECT_DOUBLE_EQ(shipped.config->camera.fy, defaults.camera.fy);
  EXPECT_DOUBLE_EQ(shipped.config->camera.cy, defaults.camera.cy);
  EXPECT_NEAR(shipped.config->mount.elevation_rad, defaults.mount.elevation_rad, 1e-4);
  EXPECT_DOUBLE_EQ(shipped.config->mount.roll_rad, defaults.mount.roll_rad);
  EXPECT_DOUBLE_EQ(shipped.config->mount.position_m.z(), defaults.mount.position_m.z());
  EXPECT_DOUBLE_EQ(shipped.config->scene.ceiling_tolerance, defaults.scene.ceiling_tolerance);
  EXPECT_DOUBLE_EQ(shipped.config->scene.cross_tee_spacing_m, defaults.scene.cross_tee_spacing_m);
  EXPECT_DOUBLE_EQ(shipped.config->min_confidence, defaults.min_confidence);
  EXPECT_EQ(shipped.config->estimator_method, vision::EstimatorMethod::kDefault);
  EXPECT_EQ(shipped.config->vehicle.wheel_radius_m, defaults.vehicle.wheel_radius_m);
  EXPECT_EQ(shipped.config->vehicle.half_wheelbase_m, defaults.vehicle.half_wheelbase_m);
  EXPECT_EQ(shipped.config->control.feedback, defaults.control.feedback);
  EXPECT_EQ(shipped.config->camera_source.source.text(), defaults.camera_source.source.text());
  EXPECT_DOUBLE_EQ(shipped.config->camera_source.rate_hz, defaults.camera_source.rate_hz);
  EXPECT_EQ(shipped.config->motor_board.port.text(), defaults.motor_board.port.text());
  EXPECT_DOUBLE_EQ(shipped.config->motor_board.watchdog_s, defaults.motor_board.watchdog_s);
  EXPECT_DOUBLE_EQ(shipped.config->control.tension_m, defaults.control.tension_m);
  EXPECT_DOUBLE_EQ(shipped.config->control.drive_lease_s, defaults.control.drive_lease_s);
  EXPECT_DOUBLE_EQ(shipped.config->control.rate_hz, defaults.control.rate_hz);
  EXPECT_EQ(shipped.config->camera_source.log_every, defaults.camera_source.log_every);
  EXPECT_EQ(shipped.config->camera_source.log_png, defaults.camera_source.log_png);
  EXPECT_EQ(shipped.config->live.open, defaults.live.open);
}

TEST(Config, TheMountsRollIsReadInDegrees) {
  const ConfigResult ok = parse_config("mount: {roll_deg: -2.5}\n", "r.yaml");
  ASSERT_TRUE(ok.config) << ok.error;
  EXPECT_NEAR(ok.config->mount.roll_rad, -2.5 * M_PI / 180, 1e-12);
  EXPECT_NEAR(ok.config->mount.elevation_rad, 27.9 * M_PI / 180, 1e-12);  // the rest stays the thesis'
}

TEST(Config, SessionLogReplayAndLiveViewKeys) {
  const ConfigResult ok = parse_config(
      "camera: {source: 'mcap:run/session.mcap', log_every: 3, log_png: true}\nlive: {open: true}\n",
      "l.yaml");
  ASSERT_TRUE(ok.config) << ok.error;
  EXPECT_EQ(ok.config->camera_source.source.kind, DeviceSource::Kind::kMcap);
  EXPECT_EQ(ok.config->camera_source.source.target, "run/session.mcap");
  EXPECT_EQ(ok.config->camera_source.log_every, 3);
  EXPECT_TRUE(ok.config->camera_source.log_png);
  EXPECT_TRUE(ok.config->live.open);
  const ConfigResult zero = parse_config("camera: {log_every: 0}\n", "z.yaml");
  EXPECT_NE(zero.error.find("camera.log_every"), std::string::npos) << zero.error;
  const ConfigResult typo = parse_config("live: {port: 8765}\n", "t.yaml");
  EXPECT_NE(typo.error.find("live.port"), std::string::npos) << typo.error;
  const ConfigResult board = parse_config("motor_board: {port: 'mcap:x.mcap'}\n", "b.yaml");
  EXPECT_FALSE(board.config);
}

TEST(Config, PartialSectionsKeepOtherDefaults) {
  const ConfigResult result = parse_config("camera:\n  width: 640\n  height: 480\n  fx: 800\n", "cam.yaml");
  ASSERT_TRUE(result.config) << result.error;
  EXPECT_EQ(result.config->camera.width, 640);
  EXPECT_DOUBLE_EQ(result.config->camera.fx, 800);
  EXPECT_DOUBLE_EQ(result.config->camera.fy, 400.35);
}

TEST(Config, DistortionAcceptsFourOrFiveCoefficients) {
  const ConfigResult four = parse_config("camera: {distortion: [-0.2, 0.05, 0.001, 0.002]}", "d.yaml");
  ASSERT_TRUE(four.config) << four.error;
  EXPECT_DOUBLE_EQ(four.config->camera.distortion[3], 0.002);
  EXPECT_DOUBLE_EQ(four.config->camera.distortion[4], 0.0);
  const ConfigResult three = parse_config("camera: {distortion: [1, 2, 3]}", "d.yaml");
  EXPECT_FALSE(three.config);
  EXPECT_NE(three.error.find("camera.distortion"), std::string::npos) << three.error;
}

struct BadConfig {
  const char* yaml;
  const char* must_mention;
};

class ConfigErrors : public ::testing::TestWithParam<BadConfig> {};

// Readable test names: what the error must mention, then the case's number (keys repeat across cases).
std::string config_case_name(const ::testing::TestParamInfo<BadConfig>& info) {
  std::string name;
  for (const char* c = info.param.must_mention; *c; ++c)
    name += std::isalnum(static_cast<unsigned char>(*c)) ? *c : '_';
  return name + "_" + std::to_string(info.index);
}

// GIVEN a watchdog at twice the engine's longest gap between commands (70 ms at 100 Hz) THEN it loads; WHEN
// no control rate can make a watchdog long enough (under twice the 66 ms telemetry period) THEN the refusal
// names none (review: "or control.rate_hz 40 or more" was advised, and 40 Hz failed too).
TEST(Config, AWatchdogIsHeldToTwiceTheLongestGapBetweenCommands) {
  EXPECT_TRUE(parse_config("motor_board: {watchdog_s: 0.14}\n", "w.yaml").config);
  EXPECT_NEAR(aumer::app::longest_command_gap_s(*parse_config("", "d.yaml").config), 0.070, 1e-12);
  EXPECT_FALSE(parse_config("motor_board: {watchdog_s: 0.139}\n", "w.yaml").config);
  for (const char* rate : {"5", "20", "100", "1000"}) {
    const ConfigResult r = parse_config(
        std::string("motor_board: {watchdog_s: 0.1}\ncontrol: {rate_hz: ") + rate + "}\n", "w.yaml");
    ASSERT_FALSE(r.config) << rate;
    EXPECT_EQ(r.error.find("or 'control.rate_hz'"), std::string::npos) << r.error;
  }
  // And where it names one, that rate loads.
  EXPECT_TRUE(parse_config("motor_board: {watchdog_s: 0.2}\ncontrol: {rate_hz: 30}\n", "w.yaml").config);
}

TEST_P(ConfigErrors, NameTheFileAndTheKey) {
  const ConfigResult result = parse_config(GetParam().yaml, "robot.yaml");
  EXPECT_FALSE(result.config);
  EXPECT_EQ(result.error.rfind("robot.yaml: ", 0), 0u) << result.error;
  EXPECT_NE(result.error.find(GetParam().must_mention), std::string::npos) << result.error;
}

INSTANTIATE_TEST_SUITE_P(
    Schema, ConfigErrors,
    ::testing::Values(
        BadConfig{"camera:\n  fxx: 400\n", "camera.fxx"},        // unknown key
        BadConfig{"camra:\n  fx: 400\n", "camra"},               // unknown section
        BadConfig{"camera:\n  fx: fast\n", "camera.fx"},         // wrong type
        BadConfig{"camera:\n  width: -3\n", "camera.width"},     // out of range
        BadConfig{"camera:\n  width: 320.5\n", "camera.width"},  // not whole
        BadConfig{"camera:\n  width: \"320\"\n", "camera.width' must be a number, not the quoted"},
        BadConfig{"mount:\n  position_m: [0, '1', 0]\n", "mount.position_m[1]"},  // quoted: text
        BadConfig{"mount:\n  position_m: [0, 1]\n", "mount.position_m"},
        BadConfig{"mount:\n  elevation_deg: 95\n", "mount.elevation_deg"},
        BadConfig{"mount:\n  roll_deg: -25\n", "mount.roll_deg"},
        BadConfig{"scene:\n  runner_spacing_m: [1]\n", "scene.runner_spacing_m"},
        BadConfig{"estimator:\n  method: magic\n", "estimator.method"},
        BadConfig{"estimator:\n  min_confidence: 1.5\n", "estimator.min_confidence"},
        BadConfig{"scene:\n  cross_tee_spacing_m: .nan\n", "scene.cross_tee_spacing_m"},
        BadConfig{"vehicle:\n  wheel_radius_m: 0\n", "vehicle.wheel_radius_m"},
        BadConfig{"control:\n  feedback: gps\n", "control.feedback"},
        // Across keys: faster than the drive train can go (it was capped without a word)
        BadConfig{"control:\n  speed_mps: 0.8\n",
                  "control.speed_mps 0.8 is above the drive train's top speed"},
        BadConfig{"control:\n  manual_speed_mps: 0.3\n", "control.manual_speed_mps"},
        BadConfig{"vehicle:\n  max_wheel_speed_radps: 2\n", "control.speed_mps 0.23 (its default) is above"},
        // Integrator tryout: faster than the board's largest reference (5 rad/s drove at 0.11 m/s, 10 not at
        // all)
        BadConfig{
            "vehicle:\n  max_wheel_speed_radps: 5\n",
            "'vehicle.max_wheel_speed_radps' 5 rad/s is above the motor board's largest speed reference, "
            "3.16 rad/s"},
        // Review: %g read 3.1600001 as "3.16 rad/s is above … 3.16 rad/s".
        BadConfig{"vehicle:\n  max_wheel_speed_radps: 3.1600001\n", "3.1600001 rad/s is above"},
        // Integrator tryout: a watchdog that braked between the commands of a slow control loop
        BadConfig{"motor_board:\n  watchdog_s: 0.1\ncontrol:\n  rate_hz: 5\n",
                  "'motor_board.watchdog_s' 0.1 s is shorter than two of the engine's longest gaps between "
                  "commands, 0.4 s at 'control.rate_hz' 5 (a command every 66 ms, at the first control step "
                  "after): the board would brake the wheels between commands; a watchdog of at least 0.4 s"},
        // Review: at the default 100 Hz a command goes every 70 ms (the telemetry period's 66 at the first
        // step after), and 0.05 s had loaded and stopped every run after 0.07 m.
        BadConfig{"motor_board:\n  watchdog_s: 0.05\n", "0.14 s at 'control.rate_hz' 100"},
        BadConfig{"motor_board:\n  watchdog_s: 0.05\ncontrol:\n  rate_hz: 20\n", "at least 0.2 s"},
        // A faster loop is named only where it would do: steps of 33 ms put a command every 67 ms.
        BadConfig{"motor_board:\n  watchdog_s: 0.2\ncontrol:\n  rate_hz: 5\n",
                  "at least 0.4 s, or 'control.rate_hz' 30 or more"},
        BadConfig{"camera: [1, 2\n", "not valid YAML"}, BadConfig{"- just\n- a list\n", "mapping"},
        // A target the wheels reach only through a wall (the console drove towards it; integrator tryout)
        BadConfig{"control:\n  lateral_target_m: 1.0\n",
                  "control.lateral_target_m 1 puts the wheels at the wall of the 2 m corridor "
                  "(half-wheelbase 0.206 m): it must be within ±0.794 m"},
        BadConfig{"vehicle:\n  half_wheelbase_m: 0.5\ncontrol:\n  lateral_target_m: -0.6\n",
                  "control.lateral_target_m -0.6 puts the wheels"},
        // A second document was ignored, typos and all (integrator tryout)
        BadConfig{
            "camera:\n  fx: 400.35\n---\ncamera:\n  fx: abc\n",
            "holds 2 YAML documents with content (separated by --- or ...; the second begins at line 3)"},
        BadConfig{"camera:\n  fx: 400.35\n...\n# next\ncamera:\n  fx: 500\n", "the second begins at line 4"},
        // A syntax error after a marker is named at its line in the file
        BadConfig{"# a config\n---\ncamera: {fx: 500\n", "line 4"}),
    config_case_name);

// Empty documents add nothing: `---` twice at the top had the whole file ignored; now its one document
// counts.
TEST(Config, EmptyDocumentsAddNothingAndTheOneDocumentIsRead) {
  const ConfigResult marked = parse_config("---\n---\ncamera:\n  fx: abc\n", "m.yaml");
  EXPECT_FALSE(marked.config);
  EXPECT_NE(marked.error.find("camera.fx"), std::string::npos) << marked.error;
  const ConfigResult trailing = parse_config("---\ncamera:\n  fx: 512\n---\n", "t.yaml");
  ASSERT_TRUE(trailing.config) << trailing.error;
  EXPECT_DOUBLE_EQ(trailing.config->camera.fx, 512);
  EXPECT_TRUE(parse_config("# nothing but a comment\n", "c.yaml").config);
  const ConfigResult directive = parse_config("%YAML 1.2\n---\ncamera:\n  fx: 500\n...\n", "d.yaml");
  ASSERT_TRUE(directive.config) << directive.error;
  EXPECT_DOUBLE_EQ(directive.config->camera.fx, 500);
  // yaml-cpp 0.7's LoadAll never returns on these (jbeder/yaml-cpp#1040; the config fuzzer found the second):
  // they must come back, whatever they read as
  for (const char* text : {",\n", "---\n,--\n", ",", "---\n---\n,\n"})
    parse_config(text, "comma.yaml");
}

// The config's corridor is the simulated scene's.
TEST(Config, TheCorridorIsTheSimulatedScenes) {
  EXPECT_EQ(2 * kHalfCorridorM, sim::CeilingScene{}.corridor_width_m);
  const ConfigResult wide = parse_config("vehicle:\n  half_wheelbase_m: 1.5\n", "w.yaml");
  EXPECT_FALSE(wide.config);
  EXPECT_NE(wide.error.find("vehicle.half_wheelbase_m"), std::string::npos) << wide.error;
}

TEST(Config, MissingFileIsNamed) {
  const ConfigResult result = load_config("/nonexistent/aumer.yaml");
  EXPECT_FALSE(result.config);
  EXPECT_NE(result.error.find("/nonexistent/aumer.yaml"), std::string::npos);
}

TEST(Config, TruncatedFilesAreNamed) {
  const std::string path = testing::TempDir() + "/truncated.yaml";
  std::ofstream(path) << "camera: {width: 320, height: 24";
  const ConfigResult result = load_config(path);
  EXPECT_FALSE(result.config);
  EXPECT_EQ(result.error.rfind(path + ": not valid YAML", 0), 0u) << result.error;
  // A tab in the indentation is named as such (yaml-cpp says "illegal map value")
  const ConfigResult tab = parse_config("camera:\n  width: 320\n\theight: 240\n", "tab.yaml");
  EXPECT_NE(tab.error.find("(line 3 is indented with a tab: YAML indents with spaces)"), std::string::npos)
      << tab.error;
  // A tab in a comment is valid YAML, and not blamed for another error (review)
  const ConfigResult comment = parse_config("camera:\n  width: 320 #\tnote\n  height: [240\n", "c.yaml");
  EXPECT_FALSE(comment.config);
  EXPECT_EQ(comment.error.find("tab"), std::string::npos) << comment.error;
}

// Integrator tryout: `file:still/` in a config worked from the config's folder and failed from anywhere else
// (a service started from /). A relative path in a file is relative to that file's folder; absolute paths and
// V4L2 devices are as written; a config given as text has no folder.
TEST(Config, RelativePathsInAFileAreRelativeToItsFolder) {
  const std::string folder = testing::TempDir() + "/relative-config";
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/a.yaml")
      << "camera: {source: 'file:still/'}\nmotor_board: {port: 'serial:board-link'}\n";
  std::ofstream(folder + "/b.yaml")
      << "camera: {source: 'mcap:run/session.mcap'}\nmotor_board: {port: /dev/ttyUSB0}\n";
  std::ofstream(folder + "/c.yaml") << "camera: {source: 'v4l2:0'}\n";
  const ConfigResult a = load_config(folder + "/a.yaml");
  ASSERT_TRUE(a.config) << a.error;
  EXPECT_EQ(a.config->camera_source.source.target, folder + "/still/");
  EXPECT_EQ(a.config->motor_board.port.target, folder + "/board-link");
  const ConfigResult b = load_config(folder + "/b.yaml");
  ASSERT_TRUE(b.config) << b.error;
  EXPECT_EQ(b.config->camera_source.source.target, folder + "/run/session.mcap");
  EXPECT_EQ(b.config->motor_board.port.target, "/dev/ttyUSB0");
  const ConfigResult c = load_config(folder + "/c.yaml");
  ASSERT_TRUE(c.config) << c.error;
  EXPECT_EQ(c.config->camera_source.source.target, "0");
  // The principal point outside the image names its values and the likely cause
  const ConfigResult off =
      parse_config("camera: {width: 320, height: 240, cx: 319.5, cy: 239.5}\n", "o.yaml");
  EXPECT_NE(off.error.find("(319.5, 239.5) must lie inside the 320x240 image (a calibration made at another "
                           "size? aumer calibrate --scale-to 320x240)"),
            std::string::npos)
      << off.error;
}

TEST(Config, MotorBoardGainsByPresetOrPair) {
  // The aumer default, the listing's gains converted (config.h), or an explicit pair; anything else names
  // the key.
  EXPECT_EQ(AumerConfig{}.motor_board.kc, kAumerGains.kc);
  EXPECT_EQ(AumerConfig{}.motor_board.ki, kAumerGains.ki);
  const ConfigResult thesis = parse_config("motor_board: {gains: thesis}\n", "t.yaml");
  ASSERT_TRUE(thesis.config) << thesis.error;
  EXPECT_EQ(thesis.config->motor_board.kc, 2);
  EXPECT_EQ(thesis.config->motor_board.ki, 1);
  const ConfigResult pair = parse_config("motor_board: {gains: [25, 10]}\n", "t.yaml");
  ASSERT_TRUE(pair.config) << pair.error;
  EXPECT_EQ(pair.config->motor_board.kc, 25);
  EXPECT_EQ(pair.config->motor_board.ki, 10);
  for (const char* bad :
       {"motor_board: {gains: stiff}\n", "motor_board: {gains: [8]}\n", "motor_board: {gains: [8, 300]}\n",
        "motor_board: {gains: [8, 2.5]}\n", "motor_board: {gains: [0, 0]}\n"}) {
    const ConfigResult r = parse_config(bad, "t.yaml");
    EXPECT_FALSE(r.config) << bad;
    EXPECT_NE(r.error.find("motor_board.gains"), std::string::npos) << r.error;
  }
}

TEST(Config, DeviceAndControlSectionsAreCheckedByName) {
  const ConfigResult ok = parse_config(
      "camera: {source: v4l2:0, rate_hz: 15}\nmotor_board: {port: /dev/ttyUSB0, baud: 115200}\n"
      "control: {controller: pure-pursuit, tension_m: 1.905}\n",
      "robot.yaml");
  ASSERT_TRUE(ok.config) << ok.error;
  EXPECT_EQ(ok.config->camera_source.source.kind, app::DeviceSource::Kind::kV4l2);
  EXPECT_EQ(ok.config->camera_source.source.target, "0");
  EXPECT_EQ(ok.config->motor_board.port.kind, app::DeviceSource::Kind::kSerial);
  EXPECT_EQ(ok.config->motor_board.port.target, "/dev/ttyUSB0");
  EXPECT_EQ(ok.config->motor_board.baud, 115200u);
  EXPECT_DOUBLE_EQ(ok.config->control.tension_m, 1.905);
  const AumerConfig defaults;
  EXPECT_TRUE(defaults.camera_source.source.is_sim()) << "nothing configured: the simulated robot";
  EXPECT_TRUE(defaults.motor_board.port.is_sim());
  // The simulated camera's looks: the config names them as sources, and writes them back the same.
  for (const char* look : {"clean", "lab"}) {
    const ConfigResult sim = parse_config(std::string("camera: {source: 'sim:") + look + "'}\n", "s.yaml");
    ASSERT_TRUE(sim.config) << sim.error;
    EXPECT_TRUE(sim.config->camera_source.source.is_sim());
    EXPECT_EQ(sim.config->camera_source.source.target, look);
    EXPECT_EQ(sim.config->camera_source.source.text(), std::string("sim:") + look);
  }
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"camera: {source: usb}", "camera.source"},
           {"camera: {source: 'file:'}", "camera.source"},
           {"camera: {source: 'sim:bright'}", "camera.source"},
           {"motor_board: {port: 'sim:lab'}", "motor_board.port"},
           {"motor_board: {baud: 1000}", "motor_board.baud"},
           {"motor_board: {baud: 14400}", "motor_board.baud"},
           // Integrator tryout: at 4800 with checks the board refused <K1> for its 66 ms period, and the host
           // blamed the board. The line must carry the board's telemetry.
           {"motor_board: {baud: 4800}",
            "motor_board.baud 4800 cannot carry the board's checked telemetry: a set takes 98 ms on it, more "
            "than "
            "its 66 ms period; 9600 baud or faster"},
           {"motor_board: {baud: 2400, check_mode: false}",
            "motor_board.baud 2400 cannot carry the board's unchecked telemetry: a set takes 158 ms"},
           {"motor_board: {check_mode: maybe}", "motor_board.check_mode"},
           // Tryout: beyond the board's 50–5000 ms, taken here and refused by the board without a word.
           {"motor_board: {watchdog_s: 8}", "motor_board.watchdog_s"},
           {"motor_board: {watchdog_s: 0.01}", "motor_board.watchdog_s"},
           {"motor_board: {port: ''}", "'motor_board.port' must not be empty"},
           {"camera: {source: 'v4l2:-1'}", "must be v4l2:INDEX (0 to 999) or v4l2:/dev/videoN"},
           {"camera: {source: 'v4l2:99999999999'}", "camera.source"},  // review: stoi threw at start
           {"camera: {source: 'v4l2:cam'}", "camera.source"},
           {"control: {controller: pid}", "control.controller"},
           {"control: {drive_lease_s: 9}", "control.drive_lease_s"},
           {"control: {speed: 1}", "control.speed"}}) {
    const ConfigResult bad = parse_config(text, "robot.yaml");
    EXPECT_FALSE(bad.config) << text;
    EXPECT_NE(bad.error.find(key), std::string::npos) << text << " -> " << bad.error;
    EXPECT_EQ(bad.error.rfind("robot.yaml: ", 0), 0u) << bad.error;
  }
}

}  // namespace
}  // namespace aumer::app

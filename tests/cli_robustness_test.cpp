// Issue 12: bad input never crashes, hangs or invents a success. Every command runs as the real binary under
// a bounded `timeout -s KILL` (a hang guard, not a timing assertion) against bad input of each class: paths
// that cannot be looked up, files that are not regular files, directories, non-finite and out-of-range
// numbers, duplicate config keys, values that would be changed silently, flags without their value,
// unwritable stdout. Each row checks: no signal, no hang, the exit code of CONVENTIONS.md, exactly one stderr
// line naming the file or option (batch errors go into the item's JSON line instead), the batch going on past
// a bad item, stdout valid JSON Lines, and no "ok": true without the data behind it.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app/cli/cli.h"
#include "core/sim/ceiling_renderer.h"
#include "hal/motor_board.h"

namespace {

namespace fs = std::filesystem;

struct Outcome {
  int status = -1;  // the shell's exit status: timeout's, which is the command's unless it was killed
  std::string out;
  std::vector<std::string> err_lines;
};

std::string slurp(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream stream(text);
  for (std::string line; std::getline(stream, line);)
    lines.push_back(line);
  return lines;
}

// The shared fixture directory: a good config and image, and every kind of bad path.
struct Fixture {
  fs::path dir;
  std::string config, good, fifo, loop, notdir, longname, dup_config, nan_config, inf_config, fifo_run;
};

bool g_fixture_made = false;

const Fixture& fixture() {
  static const Fixture f = [] {
    g_fixture_made = true;
    Fixture x;
    x.dir = fs::temp_directory_path() / ("aumer_robust_" + std::to_string(::getpid()));
    fs::remove_all(x.dir);
    fs::create_directories(x.dir / "dir");
    x.config = (x.dir / "aumer.yaml").string();
    std::ofstream(x.config) << "camera: {width: 320, height: 240}\n";
    aumer::sim::CameraPoseInWorld pose;
    pose.x_m = 0.1;
    pose.yaw_rad = 0.05;
    x.good = (x.dir / "good.png").string();
    cv::imwrite(x.good, aumer::sim::render_ceiling({}, pose, aumer::sim::CeilingScene::corridor(),
                                                   aumer::sim::SensorEffects::realistic()));
    x.fifo = (x.dir / "fifo").string();
    ::mkfifo(x.fifo.c_str(), 0600);
    x.loop = (x.dir / "loop1").string();
    fs::create_symlink(x.dir / "loop2", x.loop);
    fs::create_symlink(x.loop, x.dir / "loop2");
    std::ofstream(x.dir / "plain") << "a regular file\n";
    x.notdir = (x.dir / "plain" / "x.png").string();        // a path component that is a file: ENOTDIR
    x.longname = (x.dir / std::string(300, 'n')).string();  // ENAMETOOLONG
    x.dup_config = (x.dir / "dup.yaml").string();
    std::ofstream(x.dup_config) << "camera:\n  fx: 400\n  fx: 500\n";
    x.nan_config = (x.dir / "nan.yaml").string();
    std::ofstream(x.nan_config) << "scene:\n  runner_spacing_m: .nan\n";
    x.inf_config = (x.dir / "inf.yaml").string();
    std::ofstream(x.inf_config) << "mount:\n  elevation_deg: .inf\n";
    fs::create_directories(x.dir / "fiforun");  // an `aumer plot` directory whose CSV is a FIFO
    x.fifo_run = (x.dir / "fiforun").string();
    ::mkfifo((x.dir / "fiforun" / "trajectory.csv").c_str(), 0600);
    std::ofstream(x.dir / "out") << "a regular file where the demo wants its out/ directory\n";
    return x;
  }();
  return f;
}

// Removes the fixture directory when the test program ends (each ctest process makes its own).
class FixtureCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    if (g_fixture_made) fs::remove_all(fixture().dir);
  }
};
[[maybe_unused]] ::testing::Environment* const kCleanup =
    ::testing::AddGlobalTestEnvironment(new FixtureCleanup);

std::string expand(std::string text) {
  const Fixture& f = fixture();
  const std::pair<std::string, std::string> names[] = {{"{config}", f.config},
                                                       {"{good}", f.good},
                                                       {"{fifo}", f.fifo},
                                                       {"{loop}", f.loop},
                                                       {"{notdir}", f.notdir},
                                                       {"{long}", f.longname},
                                                       {"{dir}", f.dir.string()},
                                                       {"{dup}", f.dup_config},
                                                       {"{nan_config}", f.nan_config},
                                                       {"{inf_config}", f.inf_config},
                                                       {"{fifo_run}", f.fifo_run}};
  for (const auto& [key, value] : names)
    for (std::size_t at; (at = text.find(key)) != std::string::npos;)
      text.replace(at, key.size(), value);
  return text;
}

Outcome run(const std::string& binary, const std::string& args, const std::string& stdout_to = "") {
  const Fixture& f = fixture();
  static int counter = 0;
  const fs::path out = f.dir / ("stdout_" + std::to_string(++counter));
  const fs::path err = f.dir / ("stderr_" + std::to_string(counter));
  // The demo's default output is relative: run where out/ is a regular file, so it cannot be created.
  const std::string command = "cd " + f.dir.string() + " && timeout -s KILL 20 " + binary + " " + args +
                              " >" + (stdout_to.empty() ? out.string() : stdout_to) + " 2>" + err.string() +
                              " </dev/null";
  const int status = std::system(command.c_str());
  Outcome r;
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = stdout_to.empty() ? slurp(out) : "";
  r.err_lines = lines_of(slurp(err));
  fs::remove(out);
  fs::remove(err);
  return r;
}

// "ok": true must come with its data: at least one figure, and no value that JSON could not hold (null).
void expect_ok_has_data(const nlohmann::json& line, const std::string& text) {
  if (!line.is_object() || !line.value("ok", false)) return;
  EXPECT_GE(line.size(), 3u) << "ok without data: " << text;
  std::function<void(const nlohmann::json&)> walk = [&](const nlohmann::json& j) {
    EXPECT_FALSE(j.is_null()) << "ok with a null (non-finite) figure: " << text;
    if (j.is_structured())
      for (const auto& item : j)
        walk(item);
  };
  walk(line);
}

struct Case {
  std::string klass;        // the class of bad input
  std::string name;         // readable test name (letters, digits, _)
  std::string args;         // with {placeholders}
  int exit_code;            // CONVENTIONS.md: 2 bad usage or config, 1 failure, 0 every item attempted
  std::string mention;      // stderr's one line contains this (empty: stderr stays empty)
  std::string bad_item;     // batch: the first JSON line is ok: false, its error containing this…
  bool good_after = false;  // …and the next line, the good image, is ok: true
  std::string binary = AUMER_BINARY;
  std::string stdout_to;    // instead of capturing stdout
  std::string not_mention;  // stderr must not contain this (another option's name)
};

std::ostream& operator<<(std::ostream& os, const Case& c) {
  return os << c.klass << "/" << c.name << ": " << c.args;
}

class CliRobustness : public ::testing::TestWithParam<Case> {};

TEST_P(CliRobustness, NeverCrashesHangsOrInventsASuccess) {
  const Case& c = GetParam();
  const Outcome r = run(c.binary, expand(c.args), c.stdout_to);
  // No signal (timeout passes a child's death by signal on as 128 + N) and no hang (KILL: 137, 124).
  ASSERT_GE(r.status, 0);
  ASSERT_LT(r.status, 124) << "killed by a signal or by the hang guard";
  EXPECT_EQ(r.status, c.exit_code);
  if (c.mention.empty()) {
    EXPECT_TRUE(r.err_lines.empty()) << (r.err_lines.empty() ? "" : r.err_lines.front());
  } else {
    std::string all;
    for (const std::string& line : r.err_lines)
      all += line + "\n";
    ASSERT_EQ(r.err_lines.size(), 1u) << "stderr:\n" << all;
    const std::string& line = r.err_lines.front();
    EXPECT_NE(line.find(expand(c.mention)), std::string::npos) << line;
    if (!c.not_mention.empty()) {
      EXPECT_EQ(line.find(c.not_mention), std::string::npos) << line;
    }
    // Readable numbers: no run of 20 digits (DBL_MAX printed in full has 309).
    int digits = 0, longest = 0;
    for (char ch : line)
      longest = std::max(longest, digits = std::isdigit(static_cast<unsigned char>(ch)) ? digits + 1 : 0);
    EXPECT_LT(longest, 20) << line;
  }
  std::vector<nlohmann::json> lines;
  for (const std::string& text : lines_of(r.out)) {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << "not JSON: " << text;
    if (c.exit_code != 0 && j.is_object()) {
      EXPECT_FALSE(j.value("ok", false)) << "ok on failure: " << text;
    }
    expect_ok_has_data(j, text);
    lines.push_back(j);
  }
  if (!c.bad_item.empty()) {
    ASSERT_GE(lines.size(), 1u) << r.out;
    EXPECT_FALSE(lines[0]["ok"]) << lines[0];
    EXPECT_NE(lines[0].value("error", "").find(expand(c.bad_item)), std::string::npos) << lines[0];
    if (c.good_after) {
      ASSERT_EQ(lines.size(), 2u) << r.out;
      EXPECT_EQ(lines[1]["image"], fixture().good);
      EXPECT_TRUE(lines[1]["ok"]) << lines[1];
    }
  }
}

// Path lookups that fail (ELOOP, ENOTDIR, ENAMETOOLONG), as images, configs, scripts and directories.
const std::vector<Case> kPathCases = {
    {"PathLookup", "estimate_image_symlink_loop", "estimate --config {config} {loop} {good}", 0, "",
     "{loop}: too many levels of symbolic links", true},
    {"PathLookup", "estimate_image_not_a_directory", "estimate --config {config} {notdir} {good}", 0, "",
     "{notdir}: not a directory", true},
    {"PathLookup", "estimate_image_name_too_long", "estimate --config {config} {long} {good}", 0, "",
     "file name too long", true},
    {"PathLookup", "vp_image_symlink_loop", "vp --config {config} {loop} {good}", 0, "", "{loop}: too many"},
    {"PathLookup", "vp_image_not_a_directory", "vp --config {config} {notdir} {good}", 0, "", "{notdir}"},
    {"PathLookup", "vp_image_name_too_long", "vp --config {config} {long} {good}", 0, "", "name too long"},
    {"PathLookup", "calibrate_image_symlink_loop", "calibrate --board 9x6 --square 0.025 {loop}", 1,
     "{loop}"},
    {"PathLookup", "calibrate_image_not_a_directory", "calibrate --board 9x6 --square 0.025 {notdir}", 1,
     "{notdir}"},
    {"PathLookup", "calibrate_image_name_too_long", "calibrate --board 9x6 --square 0.025 {long}", 1,
     "name too long"},
    {"PathLookup", "estimate_config_symlink_loop", "estimate --config {loop} {good}", 2, "{loop}"},
    {"PathLookup", "vp_config_not_a_directory", "vp --config {notdir} {good}", 2, "{notdir}"},
    {"PathLookup", "render_config_name_too_long", "render --config {long} --out {dir}/r", 2, "name too long"},
    {"PathLookup", "sim_config_symlink_loop", "sim --config {loop} --out {dir}/s", 2, "{loop}"},
    {"PathLookup", "console_config_symlink_loop", "console --headless --config {loop}", 2, "{loop}"},
    {"PathLookup", "console_script_not_a_directory", "console --headless --script {notdir}", 2, "{notdir}"},
    {"PathLookup", "plot_dir_symlink_loop", "plot {loop}", 2, "{loop}"},
    {"PathLookup", "demo_out_not_a_directory", "demo --out {notdir}", 2, "{notdir}"},
    {"PathLookup", "demo_out_is_a_file", "demo --out {dir}/plain", 2, "{dir}/plain"},
    // Tryout: the message said only "cannot write to"; now also why.
    {"PathLookup", "render_out_is_a_file", "render --out {dir}/plain", 2,
     "{dir}/plain': exists and is not a folder"},
    {"PathLookup", "sim_out_is_a_file", "sim --config {config} --out {dir}/plain", 2,
     "{dir}/plain': exists and is not a folder"},
    {"PathLookup", "no_command_demo_out_cannot_be_made", "", 2, "out/demo"},
};

// Files that would block or never end: FIFOs and devices.
const std::vector<Case> kNonRegularCases = {
    {"NonRegularFile", "estimate_image_fifo", "estimate --config {config} {fifo} {good}", 0, "",
     "{fifo}: is not a regular file", true},
    {"NonRegularFile", "estimate_image_dev_zero", "estimate --config {config} /dev/zero {good}", 0, "",
     "/dev/zero: is not a regular file", true},
    {"NonRegularFile", "vp_image_fifo", "vp --config {config} {fifo} {good}", 0, "", "{fifo}"},
    {"NonRegularFile", "calibrate_image_fifo", "calibrate --board 9x6 --square 0.025 {fifo}", 1, "{fifo}"},
    {"NonRegularFile", "estimate_config_fifo", "estimate --config {fifo} {good}", 2, "{fifo}"},
    {"NonRegularFile", "estimate_config_dev_zero", "estimate --config /dev/zero {good}", 2, "/dev/zero"},
    {"NonRegularFile", "vp_config_dev_zero", "vp --config /dev/zero {good}", 2, "/dev/zero"},
    {"NonRegularFile", "render_config_fifo", "render --config {fifo} --out {dir}/r", 2, "{fifo}"},
    {"NonRegularFile", "sim_config_fifo", "sim --config {fifo} --out {dir}/s", 2, "{fifo}"},
    {"NonRegularFile", "console_config_dev_zero", "console --headless --config /dev/zero", 2, "/dev/zero"},
    {"NonRegularFile", "console_script_fifo", "console --headless --script {fifo}", 2, "{fifo}"},
    {"NonRegularFile", "plot_csv_fifo", "plot {fifo_run}", 2, "trajectory.csv"},
};

// A directory where a file is expected.
const std::vector<Case> kDirectoryCases = {
    {"Directory", "estimate_config_dir", "estimate --config {dir}/dir {good}", 2, "is a directory"},
    {"Directory", "console_config_dir", "console --headless --config {dir}/dir", 2, "is a directory"},
    {"Directory", "console_script_dir", "console --headless --script {dir}/dir", 2, "is a directory"},
    {"Directory", "estimate_image_dir", "estimate --config {config} {dir}/dir {good}", 0, "",
     "is a directory", true},
    {"Directory", "vp_image_dir", "vp --config {config} {dir}/dir", 0, "", "is a directory"},
};

// NaN and infinity, as options and as config values.
const std::vector<Case> kNonFiniteCases = {
    {"NonFinite", "sim_start_heading_nan", "sim --config {config} --out {dir}/s --start-heading nan", 2,
     "--start-heading"},
    {"NonFinite", "sim_radius_error_nan", "sim --config {config} --out {dir}/s --radius-error nan", 2,
     "--radius-error"},
    {"NonFinite", "sim_lateral_target_nan", "sim --config {config} --out {dir}/s --lateral-target nan", 2,
     "--lateral-target"},
    {"NonFinite", "sim_speed_inf", "sim --config {config} --out {dir}/s --speed inf", 2, "--speed"},
    {"NonFinite", "sim_distance_minus_inf", "sim --config {config} --out {dir}/s --distance -inf", 2,
     "--distance"},
    {"NonFinite", "sim_latency_nan", "sim --config {config} --out {dir}/s --latency nan", 2, "--latency"},
    {"NonFinite", "sim_slip_nan", "sim --config {config} --out {dir}/s --slip nan", 2, "--slip"},
    {"NonFinite", "sim_seed_nan", "sim --config {config} --out {dir}/s --seed nan", 2, "--seed"},
    {"NonFinite", "optics_focal_mm_nan", "optics --focal-mm nan", 2, "--focal-mm"},
    {"NonFinite", "optics_f_number_inf", "optics --f-number inf", 2, "--f-number"},
    {"NonFinite", "optics_subject_m_nan", "optics --subject-m NaN", 2, "--subject-m"},
    // 0 was taken as "the default" without a word (a CLI audit); left out, the default stands.
    {"OutOfRange", "optics_subject_m_zero", "optics --subject-m 0", 2, "--subject-m"},
    {"OutOfRange", "optics_coc_zero", "optics --coc-um 0", 2, "--coc-um"},
    {"NonFinite", "console_duration_nan", "console --headless --duration nan", 2, "--duration"},
    {"NonFinite", "devices_watch_inf", "devices --watch inf", 2, "--watch"},
    {"NonFinite", "calibrate_square_nan", "calibrate --board 9x6 --square nan {good}", 2, "--square"},
    {"NonFinite", "render_count_nan", "render --out {dir}/r --count nan", 2, "--count"},
    {"NonFinite", "config_value_nan", "estimate --config {nan_config} {good}", 2, "scene.runner_spacing_m"},
    {"NonFinite", "config_value_inf", "vp --config {inf_config} {good}", 2, "mount.elevation_deg"},
    // Checked before any job starts (it launched them all, each failing, the reason in runs/*/stderr.txt).
    {"NonFinite", "sweep_config_value_nan", "sweep --config {nan_config} --out {dir}/sw --distance 1", 2,
     "scene.runner_spacing_m"},
};

// Out of range: one message per option, naming it and its range in readable numbers.
const std::vector<Case> kRangeCases = {
    {"OutOfRange", "sim_speed_beyond_drive_train", "sim --config {config} --out {dir}/s --speed 100", 2,
     "--speed: 100 is out of range: must be greater than 0 and at most 3.16 m/s (the motor board's largest "
     "wheel "
     "speed"},
    {"OutOfRange", "sim_distance_zero", "sim --config {config} --out {dir}/s --distance 0", 2, "--distance",
     "", false, AUMER_BINARY, "", "--camera-rate"},
    {"OutOfRange", "sim_camera_rate_zero", "sim --config {config} --out {dir}/s --camera-rate 0", 2,
     "--camera-rate", "", false, AUMER_BINARY, "", "--distance"},
    {"OutOfRange", "sim_latency_negative", "sim --config {config} --out {dir}/s --latency -1", 2, "--latency",
     "", false, AUMER_BINARY, "", "--speed"},
    {"OutOfRange", "sim_slip_negative", "sim --config {config} --out {dir}/s --slip -0.1", 2, "--slip"},
    {"OutOfRange", "sim_start_lateral_at_the_wall", "sim --config {config} --out {dir}/s --start-lateral 0.8",
     2, "--start-lateral 0.8 puts the wheels at the wall of the 2 m corridor"},
    {"OutOfRange", "sim_lateral_target_at_the_wall",
     "sim --config {config} --out {dir}/s --lateral-target -0.9", 2, "it must be within ±0.794 m"},
    {"OutOfRange", "optics_width_zero", "optics --width 0", 2, "--width"},
    {"OutOfRange", "optics_width_fraction", "optics --width 1.5", 2, "whole number"},
    {"OutOfRange", "console_duration_negative", "console --headless --duration -1", 2, "--duration"},
    {"OutOfRange", "devices_watch_negative", "devices --watch -5", 2, "--watch"},
    {"OutOfRange", "calibrate_square_zero", "calibrate --board 9x6 --square 0 {good}", 2, "--square"},
    {"OutOfRange", "calibrate_board_overflow", "calibrate --board 99999999999x6 --square 0.02 {good}", 2,
     "--board"},
    {"OutOfRange", "render_count_huge", "render --out {dir}/r --count 1e9", 2, "--count"},
};

// Values that would be changed without a word, duplicate keys, flags without their value.
const std::vector<Case> kSilentCases = {
    {"SilentChange", "calibrate_scale_to_zero", "calibrate --board 9x6 --square 0.025 --scale-to 0x0 {good}",
     2, "--scale-to"},
    {"SilentChange", "calibrate_scale_to_garbage",
     "calibrate --board 9x6 --square 0.025 --scale-to big {good}", 2, "--scale-to"},
    {"SilentChange", "calibrate_scale_to_another_aspect",
     "calibrate --board 9x6 --square 0.025 --scale-to 320x241 {good}", 2, "changes the aspect ratio"},
    {"DuplicateKey", "config_key_twice", "estimate --config {dup} {good}", 2, "line 3: key 'fx'"},
    {"MissingValue", "estimate_config_without_value", "estimate --config", 2, "--config"},
    {"MissingValue", "sim_speed_without_value", "sim --config {config} --out {dir}/s --speed", 2, "--speed"},
    {"UnknownOption", "sweep_option_mistyped", "sweep --config {config} --out {dir}/s --tensoin 2", 2,
     "aumer sweep: unknown option '--tensoin'"},
    // Named before the missing --config (it said "--config is required": researcher tryout).
    {"UnknownOption", "estimate_unknown_before_missing_config", "estimate --bogus {good}", 2,
     "aumer estimate: unknown option '--bogus'"},
    {"UnknownOption", "vp_unknown_with_a_value", "vp --config {config} --bogus=3 {good}", 2,
     "aumer vp: unknown option '--bogus'"},
    {"UnknownOption", "estimate_unknown_short_option", "estimate -z {good}", 2,
     "aumer estimate: unknown option '-z'"},
    {"UnknownOption", "estimate_top_level_option_after_it", "estimate --version {good}", 2,
     "aumer estimate: unknown option '--version'"},
    // A CLI audit: the top level's help and exit 0, or "not expected: log1 replay".
    {"UnknownCommand", "unknown_command_with_help", "replay --help", 2, "aumer: unknown command 'replay'"},
    {"UnknownCommand", "unknown_command_with_a_file", "replay {good}", 2, "aumer: unknown command 'replay'"},
    {"MissingValue", "firmware_pty_without_value", "--pty", 2, "--pty needs a value", "", false,
     AUMER_FIRMWARE_BINARY},
    {"MissingValue", "firmware_baud_without_value", "--pty {dir}/link --baud", 2, "--baud needs a value", "",
     false, AUMER_FIRMWARE_BINARY},
    {"OutOfRange", "firmware_baud_not_standard", "--pty {dir}/link --baud 300", 2,
     "--baud must be a standard rate", "", false, AUMER_FIRMWARE_BINARY},
    // Operator tryout: in the window these did nothing, without a word.
    {"WindowOnly", "console_auto_in_the_window", "console --auto", 2,
     "--auto drives a headless session; add --headless"},
    {"WindowOnly", "console_script_in_the_window", "console --script {config}", 2,
     "--script drives a headless session; add --headless"},
};

// Output that cannot be written is a failure; render and plot print JSON Lines.
const std::vector<Case> kOutputCases = {
    {"Output", "optics_to_dev_full", "optics", 1, "cannot write the results to stdout", "", false,
     AUMER_BINARY, "/dev/full"},
    {"Output", "estimate_to_dev_full", "estimate --config {config} {good}", 1, "stdout", "", false,
     AUMER_BINARY, "/dev/full"},
    {"Output", "render_to_dev_full", "render --out {dir}/full --count 1", 1, "stdout", "", false,
     AUMER_BINARY, "/dev/full"},
};

// An empty argument (an unset variable in --out "$DIR"): `sim --out ''` wrote trajectory.csv over the working
// directory's, `--config ''` ran on the built-in defaults.
const std::vector<Case> kEmptyCases = {
    {"EmptyPath", "sim_out", "sim --config {config} --out '' --distance 1", 2, "--out is empty"},
    {"EmptyPath", "render_out", "render --out '' --count 1", 2, "--out is empty"},
    {"EmptyPath", "sweep_out", "sweep --config {config} --out '' --distance 1", 2, "--out is empty"},
    {"EmptyPath", "estimate_config", "estimate --config '' {good}", 2, "--config is empty"},
    {"EmptyPath", "vp_image", "vp --config {config} ''", 2, "images is empty"},
    {"EmptyPath", "sweep_list_element", "sweep --config {config} --out {dir}/sw --tension 1,,2 --print-jobs",
     2, "--tension '1,,2' has an empty element"},
    {"EmptyPath", "sweep_list_empty", "sweep --config {config} --out {dir}/sw --seeds '' --print-jobs", 2,
     "--seeds"},
    {"EmptyPath", "console_log", "console --headless --log '' --duration 1", 2, "--log is empty"},
    {"EmptyPath", "calibrate_out", "calibrate --board 9x6 --square 0.025 --out '' {good}", 2,
     "--out is empty"},
    // Calibrate's outputs are checked before the calibration (a bad one cost the whole run, then no result).
    {"PathLookup", "calibrate_out_in_a_missing_directory",
     "calibrate --board 9x6 --square 0.025 --out {dir}/nodir/camera.yaml {good}", 2,
     "--out {dir}/nodir/camera.yaml: its directory does not exist"},
    {"PathLookup", "calibrate_out_a_device", "calibrate --board 9x6 --square 0.025 --out /dev/full {good}", 2,
     "--out /dev/full: is not a regular file"},
    {"PathLookup", "calibrate_camera_info_a_directory",
     "calibrate --board 9x6 --square 0.025 --camera-info {dir} {good}", 2, "is not a regular file"},
    {"PathLookup", "calibrate_plots_a_file",
     "calibrate --board 9x6 --square 0.025 --plots {dir}/plain {good}", 2,
     "--plots {dir}/plain: is not a directory"},
};

std::string test_name(const ::testing::TestParamInfo<Case>& info) {
  return info.param.klass + "_" + info.param.name;
}

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (const auto* table : {&kPathCases, &kNonRegularCases, &kDirectoryCases, &kNonFiniteCases, &kRangeCases,
                            &kSilentCases, &kOutputCases, &kEmptyCases})
    cases.insert(cases.end(), table->begin(), table->end());
  return cases;
}

INSTANTIATE_TEST_SUITE_P(CliRobustness, CliRobustness, ::testing::ValuesIn(all_cases()), test_name);

TEST(CliRobustnessParser, EveryNumericOptionIsAFiniteNumberInAStatedRange) {
  EXPECT_EQ(aumer::app::numeric_options_without_bounds(), std::vector<std::string>{});
  // The option's limit is the fastest any config allows: the board's 3.16 rad/s on a 1 m wheel (the config's
  // own top speed is checked once it is read: Cli.SimAndSweepRefuseASpeedAboveTheConfigsTopSpeed).
  EXPECT_NEAR(aumer::app::largest_speed_option_mps(), 3.16, 1e-12);
}

TEST(CliRobustnessOutput, RenderAndPlotPrintAJsonSummary) {
  const fs::path dir = fixture().dir / "summary";
  const Outcome render = run(AUMER_BINARY, "render --out " + (dir / "r").string() + " --count 2 --seed 4");
  ASSERT_EQ(render.status, 0);
  const auto render_lines = lines_of(render.out);
  ASSERT_EQ(render_lines.size(), 1u) << render.out;
  const auto summary = nlohmann::json::parse(render_lines[0]);
  EXPECT_TRUE(summary["ok"]);
  EXPECT_EQ(summary["images"], 2);
  EXPECT_TRUE(fs::exists(dir / "r" / "clean_0000.png") || fs::exists(dir / "r" / "realistic_0001.png"));
  const Outcome sim =
      run(AUMER_BINARY, "sim --config " + fixture().config + " --distance 1 --out " + (dir / "s").string());
  ASSERT_EQ(sim.status, 0);
  const Outcome plot = run(AUMER_BINARY, "plot " + (dir / "s").string());
  ASSERT_EQ(plot.status, 0);
  const auto plot_lines = lines_of(plot.out);
  ASSERT_EQ(plot_lines.size(), 1u) << plot.out;
  const auto plotted = nlohmann::json::parse(plot_lines[0]);
  EXPECT_TRUE(plotted["ok"]);
  EXPECT_GE(plotted["rows"].get<int>(), 2);
  for (const auto& file : plotted["files"])
    EXPECT_TRUE(fs::exists(file.get<std::string>())) << file;
}

TEST(CliRobustnessThesis, ThesisMethodGivesNoPoseFarFromTheTruth) {
  // GIVEN hard-preset renders (the seed that gave an "ok" 12° off before the plausibility step, and two
  // lateral positions 0.78 m off, from a wall line, before the runner-pair step) and the thesis' lab, where
  // the listing answers most frames (two of them 0.15 and 0.53 m off before the runner-pair step)
  struct Set {
    const char* preset;
    int answered = 0, refused = 0;
  };
  std::vector<Set> sets{{"hard"}, {"lab"}};
  for (Set& set : sets) {
    const fs::path dir = fixture().dir / (std::string("thesis-") + set.preset);
    ASSERT_EQ(run(AUMER_BINARY,
                  std::string("render --preset ") + set.preset + " --seed 3 --count 30 --out " + dir.string())
                  .status,
              0);
    std::string images;
    for (int i = 0; i < 30; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%s_%04d.png", set.preset, i);
      images.append(" ").append((dir / name).string());
    }
    // WHEN the thesis method estimates them
    const Outcome r =
        run(AUMER_BINARY, "estimate --method thesis --config " + (dir / "config.yaml").string() + images);
    ASSERT_EQ(r.status, 0);
    // THEN every pose it does give is within 1° and 50 mm of the truth, with the scene's elevation
    struct Truth {
      double heading_deg, lateral_m, elevation_deg;
    };
    std::map<std::string, Truth> truth_of;
    const auto truth = lines_of(slurp(dir / "truth.csv"));
    for (std::size_t i = 1; i < truth.size(); ++i) {
      std::stringstream row(truth[i]);
      std::string name, heading, lateral, elevation;
      std::getline(row, name, ',');
      std::getline(row, heading, ',');
      std::getline(row, lateral, ',');
      std::getline(row, elevation, ',');
      truth_of[(dir / name).string()] = {std::stod(heading), std::stod(lateral), std::stod(elevation)};
    }
    for (const std::string& text : lines_of(r.out)) {
      const auto j = nlohmann::json::parse(text);
      if (!j["ok"]) {
        ++set.refused;
        continue;
      }
      ++set.answered;
      const Truth& t = truth_of.at(j["image"]);
      EXPECT_NEAR(j["heading_deg"].get<double>(), t.heading_deg, 1.0) << text;
      EXPECT_NEAR(j["lateral_m"].get<double>(), t.lateral_m, 0.05) << text;
      EXPECT_NEAR(j["elevation_deg"].get<double>(), t.elevation_deg, 3.0) << text;
      EXPECT_GE(j["confidence"].get<double>(), 0.5) << text;
    }
  }
  // and it still refuses some of the hard set and answers most of the lab
  EXPECT_GT(sets[0].refused, 0);
  EXPECT_GE(sets[1].answered, 20);
}

// aumer-firmware: a second instance must not take over a live LINK; stopping one removes only its own link.
TEST(CliRobustnessFirmware, SecondInstanceIsRefusedAndLinkSurvivesTheFirstsNeighbour) {
  const fs::path link = fixture().dir / "board-link";
  fs::remove(link);
  const pid_t first = ::fork();
  ASSERT_GE(first, 0);
  if (first == 0) {
    ::execl(AUMER_FIRMWARE_BINARY, AUMER_FIRMWARE_BINARY, "--pty", link.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait for the link (a hang guard of 20 s, not a timing assertion).
  for (int i = 0; i < 2000 && !fs::is_symlink(link); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::is_symlink(link));
  const fs::path target = fs::read_symlink(link);
  // Review: a chmod of the live pty, more than the stale rule's slack after the link was made, moves the
  // pty's time past the link's; the instance's lock (LINK.lock) still marks the link as live, for a second
  // instance and for the console.
  std::this_thread::sleep_for(std::chrono::milliseconds(3200));
  fs::permissions(target, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_write,
                  fs::perm_options::replace);
  {
    auto board = aumer::hal::make_serial_motor_board(link.string());
    std::string error;
    EXPECT_TRUE(board->open(error)) << "the console refused a live instance's link: " << error;
  }
  // WHEN a second instance is started on the same LINK
  const Outcome second = run(AUMER_FIRMWARE_BINARY, "--pty " + link.string());
  // THEN it refuses in one line, and the link still points at the first one's pty
  EXPECT_EQ(second.status, 1);
  ASSERT_EQ(second.err_lines.size(), 1u);
  EXPECT_NE(second.err_lines[0].find("in use"), std::string::npos) << second.err_lines[0];
  ASSERT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(fs::read_symlink(link), target);
  // WHEN the first is hung up (SIGHUP, like a closed terminal), it exits 0 and removes its link
  ::kill(first, SIGHUP);
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_FALSE(fs::exists(fs::symlink_status(link)));
  // A stale link (to a pty that is gone) may be replaced, and another file's link is not removed on exit.
  fs::create_symlink("/dev/pts/does-not-exist", link);
  const pid_t third = ::fork();
  ASSERT_GE(third, 0);
  if (third == 0) {
    ::execl(AUMER_FIRMWARE_BINARY, AUMER_FIRMWARE_BINARY, "--pty", link.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int i = 0; i < 2000 && fs::read_symlink(link) == "/dev/pts/does-not-exist"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_NE(fs::read_symlink(link), "/dev/pts/does-not-exist");
  // Someone else repoints LINK while it runs: on SIGTERM it must leave that link alone.
  fs::remove(link);
  fs::create_symlink(fixture().good, link);
  ::kill(third, SIGTERM);
  ASSERT_EQ(::waitpid(third, &status, 0), third);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  ASSERT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(fs::read_symlink(link), fixture().good);
  fs::remove(link);
}

// Integrator tryout: after a kill -9 the link stayed, and the next aumer-firmware, given the same /dev/pts/N
// by the kernel, refused its own device as "in use". A link left by a killed instance is taken over.
TEST(CliRobustnessFirmware, AStartAfterAKilledInstanceTakesItsLinkOver) {
  const fs::path link = fixture().dir / "killed-link", log = fixture().dir / "killed-link.txt";
  fs::remove(link);
  auto start = [&] {
    fs::remove(log);  // here, not in the child: the wait below must not read the last instance's log
    const pid_t pid = ::fork();
    if (pid == 0) {
      const int err = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(err, 2);
      ::execl(AUMER_FIRMWARE_BINARY, AUMER_FIRMWARE_BINARY, "--pty", link.c_str(),
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    return pid;
  };
  // Up (it says "LINK -> DEVICE" once serving) or gone; a hang guard of 20 s, not a timing assertion.
  auto serving_or_exited = [&](pid_t pid, int& status) {
    for (int i = 0; i < 2000; ++i) {
      if (::waitpid(pid, &status, WNOHANG) == pid) return false;
      if (slurp(log).find(" -> ") != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  };
  int status = 0;
  const pid_t first = start();
  ASSERT_GT(first, 0);
  ASSERT_TRUE(serving_or_exited(first, status)) << slurp(log);
  // "LINK -> /dev/pts/N, 9600 baud 8N1": the device it serves
  auto device_in = [](const std::string& text) {
    const std::size_t at = text.find(" -> ");
    return at == std::string::npos ? std::string() : text.substr(at + 4, text.find(',', at) - at - 4);
  };
  const std::string first_device = device_in(slurp(log));
  ::kill(first, SIGKILL);
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  ASSERT_TRUE(fs::is_symlink(link)) << "a killed instance cannot remove its link";
  const pid_t second = start();
  ASSERT_GT(second, 0);
  ASSERT_TRUE(serving_or_exited(second, status)) << "the second instance refused: " << slurp(log);
  const std::string second_device = device_in(slurp(log));
  ::kill(second, SIGTERM);
  ASSERT_EQ(::waitpid(second, &status, 0), second);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_FALSE(fs::exists(fs::symlink_status(link)));
  // Review: killed again, and its number taken by another program (a terminal) meanwhile, the link names a
  // live pty made after it. The console says to start aumer-firmware again on the link; that start replaces
  // the link (it refused it as "in use"), and the new instance serves its own pty.
  const pid_t third = start();
  ASSERT_TRUE(serving_or_exited(third, status)) << slurp(log);
  const std::string third_device = device_in(slurp(log));
  std::this_thread::sleep_for(std::chrono::milliseconds(3200));  // more than the rule's slack after the link
  ::kill(third, SIGKILL);
  ASSERT_EQ(::waitpid(third, &status, 0), third);
  std::vector<int> held;  // ptys opened until one has the killed instance's number
  while (held.size() < 16) {
    const int master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) break;
    held.push_back(master);
    if (ptsname(master) == third_device) break;
  }
  const bool taken = !held.empty() && ptsname(held.back()) == third_device;
  if (taken) {
    const pid_t fourth = start();
    ASSERT_TRUE(serving_or_exited(fourth, status))
        << "a link to another program's pty was refused: " << slurp(log);
    EXPECT_NE(device_in(slurp(log)), third_device);
    ::kill(fourth, SIGTERM);
    ASSERT_EQ(::waitpid(fourth, &status, 0), fourth);
    EXPECT_FALSE(fs::exists(fs::symlink_status(link)));
  }
  for (const int master : held)
    ::close(master);
  fs::remove(link);
  // The case under test is the kernel handing back the same pty; another one (a parallel test took it) is the
  // plain stale link, tested above (review).
  if (second_device != first_device)
    GTEST_SKIP() << "the second instance got " << second_device << ", not " << first_device;
}

}  // namespace

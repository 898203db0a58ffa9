// The `aumer` command line as scripts use it: exit codes, one-line errors, JSON Lines in input order.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <pty.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/select.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/input_file.h"
#include "app/config/config.h"
#include "app/version/version.h"
#include "core/sim/ceiling_renderer.h"
#include "tests/support.h"

namespace {

namespace fs = std::filesystem;

struct CommandResult {
  int exit_code;
  std::string out, err;
};

// A shell command line (sh), its stdout and stderr captured.
CommandResult run_shell(const std::string& command_line) {
  const fs::path err_file = fs::temp_directory_path() / ("aumer_cli_err_" + std::to_string(::getpid()));
  const std::string command = "(" + command_line + ") 2>" + err_file.string();
  FILE* pipe = ::popen(command.c_str(), "r");
  std::string out;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;)
    out.append(buffer, n);
  const int status = ::pclose(pipe);
  std::ifstream err_stream(err_file);
  std::stringstream err;
  err << err_stream.rdbuf();
  fs::remove(err_file);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out, err.str()};
}

CommandResult run(const std::string& arguments) {
  return run_shell(std::string(AUMER_BINARY) + " " + arguments);
}

std::string read_text(const fs::path& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

std::vector<nlohmann::json> lines_of(const std::string& text) {
  std::vector<nlohmann::json> lines;
  std::stringstream stream(text);
  for (std::string line; std::getline(stream, line);)
    lines.push_back(nlohmann::json::parse(line));
  return lines;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("aumer_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    config_ = (dir_ / "aumer.yaml").string();
    std::ofstream(config_) << "camera: {width: 320, height: 240}\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string config_;
};

TEST_F(Cli, EstimateAnswersEveryImageInOrderAndNeverInventsAPose) {
  // GIVEN a good ceiling image, a missing file, a file of garbage, a truncated PNG and a blank frame
  aumer::sim::CameraPoseInWorld pose;
  pose.x_m = 0.1;
  pose.yaw_rad = 0.05;
  const cv::Mat good = aumer::sim::render_ceiling({}, pose, aumer::sim::CeilingScene::corridor(),
                                                  aumer::sim::SensorEffects::realistic());
  const std::string good_path = (dir_ / "good.png").string();
  cv::imwrite(good_path, good);
  std::ofstream(dir_ / "garbage.png") << "this is not an image";
  std::vector<uchar> png;
  cv::imencode(".png", good, png);
  std::ofstream(dir_ / "truncated.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), 200);
  cv::imwrite((dir_ / "blank.png").string(), cv::Mat(240, 320, CV_8U, cv::Scalar(190)));
  // WHEN they are estimated in one call
  const CommandResult r = run("estimate --config " + config_ + " " + good_path + " " +
                              (dir_ / "missing.png").string() + " " + (dir_ / "garbage.png").string() + " " +
                              (dir_ / "truncated.png").string() + " " + (dir_ / "blank.png").string());
  // THEN exit 0, one line per image in order, a pose only for the good one, reasons for the others
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 5u) << r.out;
  EXPECT_EQ(lines[0]["image"], good_path);
  EXPECT_TRUE(lines[0]["ok"]);
  EXPECT_NEAR(lines[0]["heading_deg"].get<double>(), 0.05 * 180 / M_PI, 0.2);
  EXPECT_NEAR(lines[0]["lateral_m"].get<double>(), 0.1, 0.005);
  for (const char* key : {"elevation_deg", "ceiling_above_camera_m", "vp_px", "lines", "ms"})
    EXPECT_TRUE(lines[0].contains(key)) << key;
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_FALSE(lines[i]["ok"]) << lines[i];
    EXPECT_FALSE(lines[i].contains("heading_deg"));
    EXPECT_FALSE(lines[i]["error"].get<std::string>().empty());
  }
  EXPECT_NE(lines[1]["error"].get<std::string>().find("no such file"), std::string::npos);
}

TEST_F(Cli, EstimateMeasuresTheRollOnlyWhenAskedAndRefusesWhatItShows) {
  // GIVEN a realistic frame from a camera rolled 3° on its mount, and a config that says 0°
  aumer::sim::CameraPoseInWorld pose;
  pose.x_m = 0.1;
  pose.roll_rad = 3.0 * M_PI / 180;
  const std::string path = (dir_ / "rolled.png").string();
  cv::imwrite(path, aumer::sim::render_ceiling({}, pose, aumer::sim::CeilingScene::corridor(),
                                               aumer::sim::SensorEffects::realistic()));
  // WHEN it is estimated as usual: a confident wrong pose (the roll's cost, README), no roll given
  const CommandResult plain = run("estimate --config " + config_ + " " + path);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const auto plain_lines = lines_of(plain.out);
  ASSERT_EQ(plain_lines.size(), 1u);
  EXPECT_TRUE(plain_lines[0]["ok"]);
  EXPECT_GT(std::abs(plain_lines[0]["lateral_m"].get<double>() - 0.1), 0.05);
  EXPECT_FALSE(plain_lines[0].contains("roll_offset_deg"));
  // WHEN with --measure-roll: no pose, the roll measured and the key to set named
  const CommandResult measured = run("estimate --measure-roll --config " + config_ + " " + path);
  ASSERT_EQ(measured.exit_code, 0) << measured.err;
  const auto lines = lines_of(measured.out);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_FALSE(lines[0]["ok"]);
  EXPECT_NEAR(lines[0]["roll_offset_deg"].get<double>(), 3.0, 0.6);
  EXPECT_NE(lines[0]["error"].get<std::string>().find("mount.roll_deg"), std::string::npos) << lines[0];
  // AND the thesis method, which has no tees, refuses the option
  const CommandResult thesis =
      run("estimate --measure-roll --method thesis --config " + config_ + " " + path);
  EXPECT_EQ(thesis.exit_code, 2);
  EXPECT_NE(thesis.err.find("--measure-roll"), std::string::npos) << thesis.err;
}

// Researcher tryout: with --track, after a level image, images from a camera rolled 3° were answered 1.4° and
// 95 mm off: the search behind a tracked image ran without the roll check. Every image is checked now.
TEST_F(Cli, EstimateTrackedWithMeasureRollChecksEveryImage) {
  // GIVEN a level frame, then four from a camera rolled 3° on its mount, the config saying 0°
  std::vector<std::string> paths;
  for (int i = 0; i < 5; ++i) {
    aumer::sim::CameraPoseInWorld pose;
    pose.x_m = 0.05 + 0.01 * i;
    pose.y_m = 0.1 * i;
    pose.roll_rad = i == 0 ? 0.0 : 3.0 * M_PI / 180;
    paths.push_back((dir_ / ("frame" + std::to_string(i) + ".png")).string());
    cv::imwrite(paths.back(), aumer::sim::render_ceiling({}, pose, aumer::sim::CeilingScene::corridor(),
                                                         aumer::sim::SensorEffects::realistic()));
  }
  std::string images;
  for (const std::string& path : paths)
    images += " " + path;
  const CommandResult r = run("estimate --track --measure-roll --config " + config_ + images);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 5u) << r.out;
  // THEN the level one is answered with its reading, and every rolled one refused for its roll
  EXPECT_TRUE(lines[0]["ok"]) << lines[0];
  EXPECT_NEAR(lines[0]["roll_offset_deg"].get<double>(), 0.0, 0.6) << lines[0];
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_FALSE(lines[i]["ok"]) << lines[i];
    EXPECT_NE(lines[i].value("error", std::string()).find("mount.roll_deg"), std::string::npos) << lines[i];
  }
}

// The engine checks the mount's roll on its full searches until its first pose: the simulated camera rolled
// 3° beyond what the config says never gives one, and the run says why; told the roll, the robot drives.
TEST_F(Cli, SimWithARollTheConfigDoesNotKnowHasNoPoseAndSaysWhy) {
  const CommandResult r = run("sim --config " + config_ + " --out " + (dir_ / "unknown").string() +
                              " --distance 2 --mount-roll-error 3");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "unknown" / "summary.json"));
  const std::string failure = summary["failure"];
  EXPECT_EQ(
      failure.rfind("no pose: no camera frame gave an estimate (the last: the cross tees show the camera "
                    "rolled +",
                    0),
      0u)
      << failure;
  EXPECT_NE(failure.find("set mount.roll_deg to about"), std::string::npos) << failure;
  // No J without data behind it: the robot never moved, and no frame gave a pose (a CLI audit: 0.0 for
  // every scheme).
  EXPECT_EQ(summary["distance_m"].get<double>(), 0.0);
  for (const char* table : {"J_m2", "J_at_capture_m2", "thesis_J_m2"})
    for (const auto& [scheme, j] : summary[table].items())
      EXPECT_TRUE(j.is_null()) << table << "." << scheme << " = " << j;
  EXPECT_TRUE(summary["tracking_J_m2"].is_null()) << summary["tracking_J_m2"];
  const fs::path told = dir_ / "told.yaml";
  std::ofstream(told) << "mount: {roll_deg: 3}\n";
  const CommandResult ok =
      run("sim --config " + told.string() + " --out " + (dir_ / "told").string() + " --distance 2");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  const auto driven = nlohmann::json::parse(read_text(dir_ / "told" / "summary.json"));
  EXPECT_GT(driven["distance_m"].get<double>(), 1.99);
  // All but the first two frames: until its first pose the engine waits for a median of three readings.
  EXPECT_GE(driven["vision_ok_fraction"].get<double>(), 0.9);
  EXPECT_LT(std::abs(driven["final_lateral_m"].get<double>()), 0.02);
}

// A PNG or JPEG whose header gives 20 000 × 20 000 pixels is refused before it is decoded (researcher tryout:
// a 431 KB PNG took 2 s and 471 MB). Small images whose header is rewritten stand in for such files.
TEST_F(Cli, AnImageTooLargeByItsHeaderIsRefusedUndecoded) {
  const cv::Mat small(240, 320, CV_8U, cv::Scalar(128));
  auto put16 = [](std::vector<uchar>& b, size_t at, unsigned v) {
    b[at] = uchar(v >> 8);
    b[at + 1] = uchar(v);
  };
  std::vector<uchar> png, jpeg;
  cv::imencode(".png", small, png);
  put16(png, 16, 0), put16(png, 18, 20000), put16(png, 20, 0), put16(png, 22, 20000);  // IHDR width, height
  cv::imencode(".jpg", small, jpeg);
  size_t sof = 2;
  while (sof + 9 < jpeg.size() && !(jpeg[sof] == 0xFF && jpeg[sof + 1] == 0xC0))
    sof += 2 + ((size_t(jpeg[sof + 2]) << 8) | jpeg[sof + 3]);
  ASSERT_LT(sof + 9, jpeg.size()) << "no SOF0 in OpenCV's JPEG";
  put16(jpeg, sof + 5, 20000), put16(jpeg, sof + 7, 20000);  // height, width
  const std::string png_path = (dir_ / "huge.png").string(), jpeg_path = (dir_ / "huge.jpg").string();
  std::ofstream(png_path, std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
  std::ofstream(jpeg_path, std::ios::binary).write(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  for (const char* command : {"estimate --config ", "vp --config "}) {
    const CommandResult r = run(command + config_ + " " + png_path + " " + jpeg_path);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 2u) << r.out;
    for (const auto& line : lines) {
      EXPECT_FALSE(line["ok"]) << line;
      EXPECT_NE(
          line["error"].get<std::string>().find(": the image is 20000 x 20000 pixels, more than the 100 "
                                                "million read"),
          std::string::npos)
          << line;
    }
  }
}

// A machine-vision camera's 12 bits in a 16-bit PNG were cut to their high byte (0–15 of 255) and refused
// ("runner lines could not be followed"; researcher tryout). The bits the image uses are scaled to 8: the
// same pose as the 8-bit file, and a full-range 16-bit file reads as before.
TEST_F(Cli, SixteenBitImagesAreReadAtTheBitsTheyUse) {
  aumer::sim::CameraPoseInWorld pose;
  pose.x_m = 0.1;
  const cv::Mat good = aumer::sim::render_ceiling({}, pose, aumer::sim::CeilingScene::corridor(),
                                                  aumer::sim::SensorEffects::realistic());
  cv::Mat twelve_bits, full_range, colour;
  good.convertTo(twelve_bits, CV_16U, 16.0);
  good.convertTo(full_range, CV_16U, 257.0);
  cv::Mat hot_pixel = twelve_bits.clone();
  hot_pixel.at<std::uint16_t>(3, 5) = 65535;  // one pixel must not make it a 16-bit image (review)
  cv::cvtColor(twelve_bits, colour, cv::COLOR_GRAY2BGR);
  const std::string eight = (dir_ / "eight.png").string(), twelve = (dir_ / "twelve.png").string(),
                    sixteen = (dir_ / "sixteen.png").string(), hot = (dir_ / "hot.png").string(),
                    rgb = (dir_ / "rgb16.png").string(), tiff = (dir_ / "twelve.tiff").string();
  ASSERT_TRUE(cv::imwrite(eight, good) && cv::imwrite(twelve, twelve_bits) &&
              cv::imwrite(sixteen, full_range) && cv::imwrite(hot, hot_pixel) && cv::imwrite(rgb, colour) &&
              cv::imwrite(tiff, twelve_bits));
  const CommandResult r = run("estimate --config " + config_ + " " + eight + " " + twelve + " " + sixteen +
                              " " + hot + " " + rgb + " " + tiff);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 6u) << r.out;
  for (const auto& line : lines)
    ASSERT_TRUE(line["ok"]) << line;
  // The 12-bit, full-range and TIFF files give the 8-bit file's pixels exactly; the hot pixel and the colour
  // conversion move it by a hair.
  for (const char* key : {"heading_deg", "lateral_m"})
    for (size_t i = 1; i < lines.size(); ++i)
      EXPECT_NEAR(lines[i][key].get<double>(), lines[0][key].get<double>(), i == 3 || i == 4 ? 1e-3 : 0.0)
          << key << " " << lines[i]["image"];
}

// CLI review: libjpeg decodes a truncated JPEG as far as it goes and greys out the rest, and `vp` answered
// such a file with confident vanishing points. A JPEG whose image data ends before its end-of-image marker is
// refused; one with bytes after the marker (a phone's trailer) and a progressive one are read.
TEST_F(Cli, ATruncatedJpegIsRefusedAndCompleteOnesAreRead) {
  aumer::sim::CameraPoseInWorld pose;
  pose.x_m = 0.1;
  const cv::Mat good = aumer::sim::render_ceiling({}, pose, aumer::sim::CeilingScene::corridor(),
                                                  aumer::sim::SensorEffects::realistic());
  std::vector<uchar> baseline, progressive;
  cv::imencode(".jpg", good, baseline);
  cv::imencode(".jpg", good, progressive, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  const auto write = [&](const char* name, const std::vector<uchar>& bytes, std::size_t count,
                         const std::string& tail = "") {
    std::ofstream out(dir_ / name, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(count));
    out << tail;
    return (dir_ / name).string();
  };
  const std::string paths[] = {write("whole.jpg", baseline, baseline.size()),
                               write("trailer.jpg", baseline, baseline.size(), "TRAILER DATA"),
                               write("progressive.jpg", progressive, progressive.size()),
                               write("cut60.jpg", baseline, baseline.size() * 6 / 10),
                               write("cut99.jpg", baseline, baseline.size() - 8)};
  for (const char* command : {"estimate", "vp"}) {
    std::string arguments = std::string(command) + " --config " + config_;
    for (const std::string& path : paths)
      arguments += " " + path;
    const CommandResult r = run(arguments);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto lines = lines_of(r.out);
    ASSERT_EQ(lines.size(), 5u) << r.out;
    for (int i = 0; i < 3; ++i)
      EXPECT_TRUE(lines[i]["ok"]) << command << " " << lines[i];
    for (int i = 3; i < 5; ++i) {
      EXPECT_FALSE(lines[i]["ok"]) << command << " " << lines[i];
      EXPECT_NE(lines[i]["error"].get<std::string>().find("JPEG is truncated"), std::string::npos)
          << lines[i];
    }
  }
}

// A bug report or a result names its build: `aumer --version` prints the version and the commit, as the logs
// and summaries record them.
TEST_F(Cli, VersionNamesTheBuildsCommit) {
  const CommandResult r = run("--version");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, std::string("aumer ") + aumer::app::version() + "\n");
  const std::string version = aumer::app::version();
  EXPECT_EQ(version.rfind("0.1.0 (", 0), 0u) << version;
  // The commit is the source tree's HEAD, as git names it, not one frozen at configure time.
  const CommandResult head = run_shell("git -C " AUMER_SOURCE_DIR " rev-parse --short=12 HEAD");
  if (head.exit_code == 0 && !head.out.empty()) {
    EXPECT_NE(version.find("(" + head.out.substr(0, 12)), std::string::npos) << version << " vs " << head.out;
  }
}

// An integrator installs aumer (`cmake --install`) on the robot's computer and the source tree is not there:
// the installed binary must find its sample images and default config under its own prefix.
TEST_F(Cli, AnInstalledAumerRunsTheDemoFromItsOwnPrefix) {
  // GIVEN the build installed into an empty prefix
  const fs::path prefix = dir_ / "prefix";
  const CommandResult install =
      run_shell("cmake --install " + std::string(AUMER_BUILD_DIR) + " --prefix " + prefix.string());
  ASSERT_EQ(install.exit_code, 0) << install.out << install.err;
  for (const char* file : {"bin/aumer", "bin/aumer-firmware", "share/aumer/config/aumer.yaml",
                           "share/aumer/media/realistic_0000.png", "share/doc/aumer/README.md"})
    EXPECT_TRUE(fs::is_regular_file(prefix / file)) << file;
  // WHEN the installed binary runs the demo
  const CommandResult demo =
      run_shell((prefix / "bin" / "aumer").string() + " demo --out " + (dir_ / "demo").string());
  // THEN every image it estimated is the installed copy, not the source tree's
  EXPECT_EQ(demo.exit_code, 0) << demo.err;
  const auto lines = lines_of(demo.out);
  EXPECT_EQ(lines.size(), 6u) << demo.out;
  const std::string installed_media = (prefix / "share" / "aumer" / "media").string();
  for (const auto& line : lines)
    EXPECT_EQ(line["image"].get<std::string>().rfind(installed_media, 0), 0u) << line;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "demo" / "realistic_0000.png"));
}

TEST_F(Cli, ThesisMethodIsSelectable) {
  const std::string path = (dir_ / "clean.png").string();
  aumer::sim::CeilingScene scene;  // the Fig. 6.4 scene: runners dominant (doors defeat the listing's 0.55)
  scene.cross_tee_spacing_m = 0;
  scene.door_spacing_m = 0;
  cv::imwrite(path, aumer::sim::render_ceiling({}, {}, scene, aumer::sim::SensorEffects::clean()));
  EXPECT_TRUE(lines_of(run("estimate --method thesis-chapter --config " + config_ + " " + path).out).size() ==
              1);
  const CommandResult r = run("estimate --method thesis --config " + config_ + " " + path);
  EXPECT_EQ(r.exit_code, 0);
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_TRUE(lines[0]["ok"]) << lines[0];
  EXPECT_EQ(run("estimate --method magic --config " + config_ + " " + path).exit_code, 2);
}

TEST_F(Cli, BadUsageAndBadConfigExit2WithOneLine) {
  const CommandResult no_config = run("estimate some.png");
  EXPECT_EQ(no_config.exit_code, 2);
  EXPECT_EQ(std::count(no_config.err.begin(), no_config.err.end(), '\n'), 1) << no_config.err;
  EXPECT_TRUE(no_config.out.empty());

  const std::string broken = (dir_ / "broken.yaml").string();
  std::ofstream(broken) << "camera:\n  fx: -4\n";
  const CommandResult bad_config = run("estimate --config " + broken + " x.png");
  EXPECT_EQ(bad_config.exit_code, 2);
  EXPECT_NE(bad_config.err.find(broken), std::string::npos);
  EXPECT_NE(bad_config.err.find("camera.fx"), std::string::npos);

  EXPECT_EQ(run("estimate --config /nonexistent.yaml x.png").exit_code, 2);
  EXPECT_EQ(run("vp --config " + broken + " x.png").exit_code, 2);
  EXPECT_EQ(run("no-such-command").exit_code, 2);
  EXPECT_EQ(run("estimate --help").exit_code, 0);
  EXPECT_EQ(run("vp --help").exit_code, 0);
}

TEST_F(Cli, VpReportsUnitDirectionsAndANormalisedHorizon) {
  const std::string path = (dir_ / "scene.png").string();
  aumer::sim::CameraPoseInWorld pose;
  pose.elevation_rad = 0.3;
  pose.yaw_rad = 0.2;
  cv::imwrite(path, aumer::sim::render_ceiling({}, pose, aumer::sim::CeilingScene::corridor(),
                                               aumer::sim::SensorEffects::clean()));
  const CommandResult r = run("vp --config " + config_ + " " + path + " " + (dir_ / "missing.jpg").string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 2u);
  ASSERT_TRUE(lines[0]["ok"]) << lines[0];
  ASSERT_EQ(lines[0]["vps"].size(), 3u);
  for (const auto& d : lines[0]["vps"]) {
    const double n = std::hypot(d[0].get<double>(), d[1].get<double>(), d[2].get<double>());
    EXPECT_NEAR(n, 1.0, 1e-3);
  }
  const auto& h = lines[0]["horizon"];
  EXPECT_NEAR(std::hypot(h[0].get<double>(), h[1].get<double>()), 1.0, 1e-5);
  EXPECT_GE(lines[0]["vertical"].get<int>(), 0);
  EXPECT_FALSE(lines[1]["ok"]);
  // Every line has "ms", as estimate's do (a missing file: no search, 0).
  for (const auto& line : lines)
    ASSERT_TRUE(line.contains("ms")) << line;
  EXPECT_EQ(lines[1]["ms"].get<double>(), 0.0);
}

}  // namespace

namespace {

TEST_F(Cli, CalibrateWritesConfigCameraInfoPlotsAndSkipsBadImages) {
  const fs::path data = "/usr/share/doc/opencv-doc/examples/data";
  if (!fs::exists(data / "left01.jpg")) GTEST_SKIP() << "opencv-doc is not installed";
  std::string images;
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    images.append(" ").append((data / name).string());  // (not " " + s: GCC 12 -Wrestrict false positive)
  }
  const std::string blank = (dir_ / "no_board.png").string();
  cv::imwrite(blank, cv::Mat(480, 640, CV_8U, cv::Scalar(128)));
  const std::string out = (dir_ / "camera.yaml").string(), info = (dir_ / "camera_info.yaml").string();
  const fs::path plots = dir_ / "plots";
  const CommandResult r = run("calibrate --board 9x6 --square 0.025 --scale-to 320x240 --out " + out +
                              " --camera-info " + info + " --plots " + plots.string() + images + " " + blank);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 1u);
  const auto& j = lines[0];
  EXPECT_TRUE(j["ok"]);
  EXPECT_EQ(j["images_used"], 13);
  EXPECT_LT(j["rms_px"].get<double>(), 0.5);
  EXPECT_EQ(j["width"], 320);
  // §7.2: halving the resolution halves the focal length; the centre moves by the pixel-centre rule.
  EXPECT_NEAR(j["fx"].get<double>(), 535.9 / 2, 0.01 * 535.9 / 2);
  // Each estimate's σ, at the output's size (1.36 px at 640 × 480 for these views).
  EXPECT_GT(j["sigma"]["fx"].get<double>(), 0.0);
  EXPECT_LT(j["sigma"]["fx"].get<double>(), 0.01 * j["fx"].get<double>());
  ASSERT_EQ(j["sigma"]["distortion"].size(), 5u);
  EXPECT_TRUE(j["sigma"]["distortion"][4].is_number()) << "the full model fits k3";
  ASSERT_EQ(j["skipped"].size(), 1u);
  EXPECT_EQ(j["skipped"][0]["image"], blank);
  EXPECT_EQ(j["per_image"].size(), 13u);
  // The written camera: section is a valid configuration with the same numbers.
  const auto config = aumer::app::load_config(out);
  ASSERT_TRUE(config.config) << config.error;
  EXPECT_EQ(config.config->camera.width, 320);
  EXPECT_NEAR(config.config->camera.fx, j["fx"].get<double>(), 1e-3);
  std::ifstream info_file(info);
  std::stringstream info_text;
  info_text << info_file.rdbuf();
  for (const char* key : {"camera_matrix:", "distortion_model: plumb_bob", "distortion_coefficients:",
                          "rectification_matrix:", "projection_matrix:", "image_width: 320"})
    EXPECT_NE(info_text.str().find(key), std::string::npos) << key;
  for (const char* plot : {"radial.png", "tangential.png", "coverage.png"})
    EXPECT_FALSE(cv::imread((plots / plot).string()).empty()) << plot;
}

// aumer under a file-size limit (RLIMIT_FSIZE, 512-byte blocks in sh), the way a full disk fails its writes
// (EFBIG instead of ENOSPC; SIGXFSZ ignored, as a full disk sends no signal).
CommandResult run_with_file_size_limit(int blocks, const std::string& arguments) {
  return run_shell("ulimit -f " + std::to_string(blocks) + " && trap '' XFSZ && exec " + AUMER_BINARY + " " +
                   arguments);
}

TEST_F(Cli, OutputFilesThatCannotBeWrittenInFullFailTheRunWithExit1) {
  // GIVEN room for a few kilobytes: render's config.yaml fits, its first image does not
  const fs::path small = dir_ / "small";
  const CommandResult render = run_with_file_size_limit(8, "render --out " + small.string() + " --count 2");
  EXPECT_EQ(render.exit_code, 1) << render.err;
  const std::string image = (small / "realistic_0000.png").string();
  EXPECT_NE(render.err.find("aumer render: cannot write " + image + ": file too large"), std::string::npos)
      << render.err;
  EXPECT_EQ(render.err.find("libpng"), std::string::npos) << "the encoder's own message stays off stderr";
  auto lines = lines_of(render.out);
  ASSERT_EQ(lines.size(), 1u) << render.out;
  EXPECT_FALSE(lines[0]["ok"].get<bool>());
  EXPECT_EQ(lines[0]["error"], "cannot write " + image + ": file too large");
  EXPECT_FALSE(fs::exists(image)) << "whole or not at all";
  EXPECT_FALSE(fs::exists(small / "truth.csv")) << "no truth for images that are not there";
  // AND room for all but the last few hundred bytes of an image (cv::imwrite let such a PNG through as
  // written: its last write and its close go unchecked)
  const fs::path whole = dir_ / "whole";
  ASSERT_EQ(run("render --out " + whole.string() + " --count 1 --seed 3").exit_code, 0);
  const auto image_bytes = fs::file_size(whole / "realistic_0000.png");
  ASSERT_GT(image_bytes % 512, 0u) << "the limit below must fall inside the image";
  const fs::path cut = dir_ / "cut";
  const CommandResult short_by_a_block = run_with_file_size_limit(
      int(image_bytes / 512), "render --out " + cut.string() + " --count 1 --seed 3");
  EXPECT_EQ(short_by_a_block.exit_code, 1) << short_by_a_block.err << " (" << image_bytes << " bytes)";
  EXPECT_FALSE(fs::exists(cut / "realistic_0000.png"));
  // AND plot, whose charts do not fit beside a short run's trajectory.csv, says so on stdout (it exited 2)
  const fs::path run_dir = dir_ / "run";
  ASSERT_EQ(run("sim --config " + config_ + " --distance 1 --out " + run_dir.string()).exit_code, 0);
  const CommandResult plot = run_with_file_size_limit(8, "plot " + run_dir.string());
  EXPECT_EQ(plot.exit_code, 1) << plot.err;
  lines = lines_of(plot.out);
  ASSERT_EQ(lines.size(), 1u) << plot.out;
  EXPECT_FALSE(lines[0]["ok"].get<bool>());
  EXPECT_EQ(lines[0]["error"], "cannot write " + (run_dir / "trajectory.png").string() + ": file too large");
  EXPECT_FALSE(fs::exists(run_dir / "trajectory.png"));
  // AND the demo, whose overlays do not fit, names how many failed and the first file with its reason
  const fs::path overlays = dir_ / "overlays";
  const CommandResult demo = run_with_file_size_limit(8, "demo --out " + overlays.string());
  EXPECT_EQ(demo.exit_code, 1) << demo.err;
  const std::string first_overlay = (overlays / "corridor_0000.png").string();
  EXPECT_NE(demo.err.find("cannot write 6 overlays of the 6 images to " + overlays.string() +
                          "/ (first: " + first_overlay + ": file too large)"),
            std::string::npos)
      << demo.err;
  EXPECT_FALSE(fs::exists(first_overlay));
  // AND calibrate, whose plots do not fit, says so on stdout as well and leaves the camera file as it was
  const fs::path data = "/usr/share/doc/opencv-doc/examples/data";
  if (!fs::exists(data / "left01.jpg")) GTEST_SKIP() << "opencv-doc is not installed";
  std::string images;
  for (int i : {1, 2, 3, 4, 5, 6})
    images.append(" ").append((data / ("left0" + std::to_string(i) + ".jpg")).string());
  fs::create_directory(dir_ / "plots");
  const std::string camera = (dir_ / "cam.yaml").string();
  std::ofstream(camera) << "camera:\n  fx: 400\n";
  const CommandResult calibrate =
      run_with_file_size_limit(8, "calibrate --board 9x6 --square 0.025 --out " + camera + " --plots " +
                                      (dir_ / "plots").string() + images);
  EXPECT_EQ(calibrate.exit_code, 1) << calibrate.err;
  lines = lines_of(calibrate.out);
  ASSERT_EQ(lines.size(), 1u) << calibrate.out;
  EXPECT_FALSE(lines[0]["ok"].get<bool>());
  EXPECT_EQ(lines[0]["error"],
            "cannot write " + (dir_ / "plots" / "radial.png").string() + ": file too large");
  EXPECT_EQ(calibrate.err.find("libpng"), std::string::npos) << calibrate.err;
  EXPECT_EQ(read_text(camera), "camera:\n  fx: 400\n") << "a failed run replaced the camera file";
  // AND --out and --camera-info naming one file are refused before the work (a CLI audit: the camera_info
  // replaced camera.yaml, and the run blamed a missing file), also when spelled differently
  const std::string info = (dir_ / "info.yaml").string();
  std::ofstream(info) << "old\n";
  const CommandResult same = run("calibrate --board 9x6 --square 0.025 --out " + info + " --camera-info " +
                                 (dir_ / "." / "info.yaml").string() + images);
  EXPECT_EQ(same.exit_code, 2) << same.err;
  EXPECT_NE(same.err.find("name the same file"), std::string::npos) << same.err;
  EXPECT_EQ(read_text(info), "old\n");
  // AND when camera.yaml can be written but camera_info cannot, neither is replaced: the two are written
  // whole before either is renamed, to temporary files of their own (a user's info.yaml.tmp is left alone)
  std::ofstream(info + ".tmp") << "mine\n";
  std::string error;
  EXPECT_FALSE(aumer::app::write_text_files(
      {{camera, "camera:\n  fx: 500\n"}, {(dir_ / "gone" / "info.yaml").string(), "new\n"}}, error));
  EXPECT_NE(error.find("info.yaml: no such file or directory"), std::string::npos) << error;
  EXPECT_EQ(read_text(camera), "camera:\n  fx: 400\n") << "camera.yaml was replaced without its camera_info";
  EXPECT_FALSE(
      aumer::app::write_text_files({{info, "a\n"}, {(dir_ / "." / "info.yaml").string(), "b\n"}}, error));
  EXPECT_NE(error.find("the same file as"), std::string::npos) << error;
  EXPECT_EQ(read_text(info), "old\n");
  ASSERT_TRUE(aumer::app::write_text_files({{camera, "camera:\n  fx: 500\n"}, {info, "new\n"}}, error))
      << error;
  EXPECT_EQ(read_text(info), "new\n");
  EXPECT_EQ(read_text(info + ".tmp"), "mine\n");
  for (const auto& entry : fs::directory_iterator(dir_))
    EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos)
        << entry.path() << " left behind";
}

// A second render into a folder left the first one's extra images beside its truth.csv (researcher tryout):
// a render's images are replaced, other files are left alone.
// Researcher tryout: render's config.yaml held 6 significant digits (fx 268.037 for a calibrated
// 268.0371057), so it was not quite the config the images were made with. It reads back as given.
TEST_F(Cli, RenderWritesTheConfigItRenderedWithAsGiven) {
  const fs::path calibrated = dir_ / "calibrated.yaml";
  std::ofstream(calibrated) << "camera:\n  fx: 268.0371057\n  fy: 268.4125903\n  cx: 170.9351\n"
                               "mount:\n  elevation_deg: 27.123456789\n";
  const fs::path out = dir_ / "calibrated";
  ASSERT_EQ(run("render --config " + calibrated.string() + " --out " + out.string() + " --count 1").exit_code,
            0);
  const auto given = aumer::app::load_config(calibrated.string());
  const auto written = aumer::app::load_config((out / "config.yaml").string());
  ASSERT_TRUE(given.config && written.config) << written.error;
  EXPECT_EQ(written.config->camera.fx, given.config->camera.fx);
  EXPECT_EQ(written.config->camera.fy, given.config->camera.fy);
  EXPECT_EQ(written.config->camera.cx, given.config->camera.cx);
  EXPECT_NEAR(written.config->mount.elevation_rad, given.config->mount.elevation_rad, 1e-12);
  EXPECT_NE(read_text(out / "config.yaml").find("elevation_deg: 27.123456789\n"), std::string::npos)
      << read_text(out / "config.yaml");
}

TEST_F(Cli, RenderReplacesAnEarlierRendersImagesInItsFolder) {
  const fs::path out = dir_ / "rr";
  ASSERT_EQ(run("render --out " + out.string() + " --count 3 --seed 1").exit_code, 0);
  const CommandResult lab = run("render --out " + out.string() + " --preset lab --count 1 --seed 1");
  ASSERT_EQ(lab.exit_code, 0) << lab.err;
  EXPECT_EQ(nlohmann::json::parse(lab.out)["earlier_images_removed"], 3);
  std::ofstream(out / "notes.txt") << "mine\n";
  const CommandResult second = run("render --out " + out.string() + " --count 2 --seed 2");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(nlohmann::json::parse(second.out)["earlier_images_removed"], 1);
  std::set<std::string> files;
  for (const auto& entry : fs::directory_iterator(out))
    files.insert(entry.path().filename().string());
  EXPECT_EQ(files, (std::set<std::string>{"config.yaml", "notes.txt", "realistic_0000.png",
                                          "realistic_0001.png", "truth.csv"}));
  const std::string truth = read_text(out / "truth.csv");
  EXPECT_EQ(std::count(truth.begin(), truth.end(), '\n'), 3) << truth;
}

// Four shots of one board pose a few pixels apart gave fx 613 for 536, "ok", at 0.16 px RMS (integrator
// tryout): refused now, and the camera file is left as it was.
TEST_F(Cli, CalibrateRefusesViewsThatLeaveTheIntrinsicsUndetermined) {
  const fs::path data = "/usr/share/doc/opencv-doc/examples/data";
  if (!fs::exists(data / "left01.jpg")) GTEST_SKIP() << "opencv-doc is not installed";
  const cv::Mat photo = cv::imread((data / "left01.jpg").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(photo.empty());
  std::string images;
  const int shifts_px[][2] = {{0, 0}, {3, 0}, {0, 4}, {-5, -2}};
  int shot = 0;
  for (const auto& [du, dv] : shifts_px) {
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, du, 0, 1, dv);
    cv::Mat shifted;
    cv::warpAffine(photo, shifted, shift, photo.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    const std::string name = (dir_ / ("burst_" + std::to_string(shot++) + ".png")).string();
    ASSERT_TRUE(cv::imwrite(name, shifted));
    images.append(" ").append(name);
  }
  const std::string camera = (dir_ / "cam.yaml").string();
  std::ofstream(camera) << "camera:\n  fx: 400\n";
  const CommandResult r = run("calibrate --board 9x6 --square 0.025 --out " + camera + images);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 1u) << r.out;
  EXPECT_FALSE(lines[0]["ok"].get<bool>());
  EXPECT_EQ(lines[0]["error"].get<std::string>().rfind(
                "the views leave the intrinsics undetermined: the board's orientation differs by ", 0),
            0u)
      << r.out;
  EXPECT_EQ(read_text(camera), "camera:\n  fx: 400\n");
}

TEST_F(Cli, CalibrateRefusesBadUsageAndReportsTooFewBoards) {
  EXPECT_EQ(run("calibrate --board 9by6 --square 0.025 x.png").exit_code, 2);
  EXPECT_EQ(run("calibrate --board 9x6 --square -1 x.png").exit_code, 2);
  EXPECT_EQ(run("calibrate --board 9x6 --square 0.025 --model trial9 x.png").exit_code, 2);
  const CommandResult none = run("calibrate --board 9x6 --square 0.025 " + (dir_ / "missing.png").string());
  EXPECT_EQ(none.exit_code, 1);
  const auto lines = lines_of(none.out);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_FALSE(lines[0]["ok"]);
  EXPECT_EQ(lines[0]["skipped"][0]["reason"], "no such file or directory");
}

TEST_F(Cli, OpticsReproducesTheThesisLens) {
  const CommandResult r = run("optics");
  ASSERT_EQ(r.exit_code, 0);
  const auto j = lines_of(r.out).at(0);
  EXPECT_NEAR(j["fov_diagonal_deg"].get<double>(), 53.0, 0.1);
  EXPECT_NEAR(j["angular_resolution_deg"].get<double>(), 0.071, 0.001);
  EXPECT_NEAR(j["hyperfocal_m"].get<double>(), 1.65, 0.005);
  EXPECT_TRUE(j["depth_of_field_far_m"].is_null());  // infinite at the hyperfocal distance
  EXPECT_GT(j["depth_of_focus_far_mm"].get<double>(), j["depth_of_focus_near_mm"].get<double>());
  // A blur cone c·N as long as the focal length leaves the far depth of focus unbounded: null, not the
  // negative millimetres eq. 5.12 gives there (a CLI audit)
  const CommandResult wide = run("optics --focal-mm 0.1 --f-number 128 --pixel-um 100");
  ASSERT_EQ(wide.exit_code, 0) << wide.err;
  EXPECT_TRUE(lines_of(wide.out).at(0)["depth_of_focus_far_mm"].is_null()) << wide.out;
}

}  // namespace

namespace {

// CLI review: on a full disk calibrate left a 0-byte camera.yaml (a valid config of built-in defaults) and
// said ok. A written file is whole or absent, and only a regular file is ever replaced.
TEST_F(Cli, TextFilesAreWrittenWholeOrNotAtAll) {
  std::string error;
  const std::string path = (dir_ / "camera.yaml").string();
  ASSERT_TRUE(aumer::app::write_text_file(path, "camera:\n  fx: 400\n", error)) << error;
  EXPECT_EQ(read_text(path), "camera:\n  fx: 400\n");
  // A new file's mode is the umask's, as a plain open would make it (the temporary file's is 0600)
  const mode_t mask = umask(0);
  umask(mask);
  EXPECT_EQ(fs::status(path).permissions(), fs::perms(0666 & ~mask));
  EXPECT_FALSE(aumer::app::write_text_file((dir_ / "missing" / "camera.yaml").string(), "x", error));
  EXPECT_NE(error.find("no such file or directory"), std::string::npos) << error;
  EXPECT_FALSE(aumer::app::write_text_file("/dev/full", "x", error));
  EXPECT_NE(error.find("/dev/full: is not a regular file"), std::string::npos) << error;
  EXPECT_TRUE(fs::is_character_file("/dev/full"));
  fs::create_directory(dir_ / "a_directory");
  EXPECT_FALSE(aumer::app::write_text_file((dir_ / "a_directory").string(), "x", error));
  EXPECT_TRUE(fs::is_directory(dir_ / "a_directory"));
  EXPECT_EQ(read_text(path), "camera:\n  fx: 400\n") << "a failed write leaves the old file as it was";
}

TEST_F(Cli, SimIsDeterministicForASeedAndWritesTheContractFiles) {
  const std::string args =
      "sim --config " + config_ + " --distance 3 --seed 7 --camera-rate 5 --latency 0.1 --out ";
  const CommandResult first = run(args + (dir_ / "a").string());
  const CommandResult second = run(args + (dir_ / "b").string());
  ASSERT_EQ(first.exit_code, 0) << first.err;
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(read_text(dir_ / "a" / "trajectory.csv"), read_text(dir_ / "b" / "trajectory.csv"));
  auto summary = nlohmann::json::parse(read_text(dir_ / "a" / "summary.json"));
  auto other = nlohmann::json::parse(read_text(dir_ / "b" / "summary.json"));
  for (auto* s : {&summary, &other}) {
    s->erase("wall_s");
    s->erase("real_time_factor");
  }
  EXPECT_EQ(summary, other);
  EXPECT_EQ(summary["aumer"], aumer::app::version()) << "the run names the build that produced it";
  EXPECT_TRUE(summary["ok"]);
  EXPECT_FALSE(summary["failed"]);
  EXPECT_NEAR(summary["distance_m"].get<double>(), 3.0, 0.01);
  for (const char* key :
       {"enc", "enc_heading", "enc_heading_lateral", "vel", "vel_heading", "vel_heading_lateral"})
    EXPECT_TRUE(summary["J_m2"].contains(key)) << key;
  for (const char* key :
       {"duration_s", "max_abs_heading_deg", "final_lateral_m", "vision_ok_fraction", "tracking_J_m2"})
    EXPECT_TRUE(summary.contains(key)) << key;
  // 3 m leaves no metre after the first 3 m: no settled RMS (it was one over the last 1.6 mm; tryout)
  EXPECT_TRUE(summary["heading_rms_after_3m_deg"].is_null()) << summary["heading_rms_after_3m_deg"];
  EXPECT_TRUE(summary["lateral_rms_after_3m_m"].is_null()) << summary["lateral_rms_after_3m_m"];
  // 4 m has its metre, counted from the 3 m mark (review: it was counted from the first sample past it)
  ASSERT_EQ(run("sim --config " + config_ + " --distance 4 --out " + (dir_ / "four").string()).exit_code, 0);
  const auto four = nlohmann::json::parse(read_text(dir_ / "four" / "summary.json"));
  EXPECT_TRUE(four["heading_rms_after_3m_deg"].is_number()) << four["heading_rms_after_3m_deg"];
  const std::string csv = read_text(dir_ / "a" / "trajectory.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  for (const char* column : {"t_s", "x_true_m", "y_true_m", "heading_true_deg", "x_enc_m", "heading_enc_deg",
                             "x_enc_heading_m", "x_vel_heading_lateral_m"})
    EXPECT_NE(header.find(column), std::string::npos) << column;
  // The last row is the run's final state (researcher tryout: the rows every 50 ms stopped short of it).
  const std::string last_row = csv.substr(csv.rfind('\n', csv.size() - 2) + 1);
  EXPECT_NEAR(std::stod(last_row), summary["duration_s"].get<double>(), 5e-4) << last_row;
  EXPECT_NEAR(std::stod(last_row.substr(last_row.find(',', last_row.find(',') + 1) + 1)),
              summary["distance_m"].get<double>(), 1e-4)
      << last_row;
  // A different seed gives a different run (slip and sensor noise are random).
  ASSERT_EQ(run("sim --config " + config_ + " --distance 3 --seed 8 --camera-rate 5 --latency 0.1 --out " +
                (dir_ / "c").string())
                .exit_code,
            0);
  EXPECT_NE(read_text(dir_ / "a" / "trajectory.csv"), read_text(dir_ / "c" / "trajectory.csv"));
}

TEST_F(Cli, SimReportsAStartHeadingOfMinus180As180) {
  // Headings are in (−180°, 180°] (CONVENTIONS.md); the option takes [−180, 180].
  const CommandResult result = run("sim --config " + config_ + " --distance 0.3 --start-heading -180 --out " +
                                   (dir_ / "back").string());
  // THEN the robot, set down facing back along the corridor, tracks the line the other way (the runners look
  // the same both ways), and the run ends when it has covered the distance along −Y, saying so
  EXPECT_EQ(result.exit_code, 1) << result.err;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "back" / "summary.json"));
  EXPECT_EQ(summary["start_heading_deg"], 180.0);
  EXPECT_NE(summary["failure"].get<std::string>().find("drove the wrong way: 0.3 m along -Y"),
            std::string::npos)
      << summary["failure"];
  EXPECT_NEAR(summary["distance_m"].get<double>(), -0.3, 0.01);
  EXPECT_LT(summary["duration_s"].get<double>(), 10.0);  // simulated time: not the 13.9 s limit's "stuck"
  const std::string csv = read_text(dir_ / "back" / "trajectory.csv");
  EXPECT_NE(csv.find("\n0.001,0.00000,0.00000,180.0000,"), std::string::npos) << csv.substr(0, 300);
  EXPECT_EQ(csv.find(",-180.0000"), std::string::npos);
}

TEST_F(Cli, SimThesisRunShowsOdometryDriftThatVisionRemoves) {
  // The thesis experiment with its defaults: 13.2 m at 0.23 m/s, 2 Hz camera, 0.5 s latency.
  const CommandResult r = run("sim --config " + config_ + " --out " + (dir_ / "thesis").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "thesis" / "summary.json"));
  EXPECT_NEAR(summary["distance_m"].get<double>(), 13.2, 0.01);
  EXPECT_GT(summary["vision_ok_fraction"].get<double>(), 0.95);
  const auto& J = summary["J_m2"];
  EXPECT_GT(J["enc"].get<double>(), 10 * J["enc_heading"].get<double>());
  EXPECT_GT(J["vel"].get<double>(), 10 * J["vel_heading"].get<double>());
  EXPECT_EQ(run("sim --config " + config_ + " --distance -1 --out " + (dir_ / "x").string()).exit_code, 2);
}

// Review: the thesis' schemes take a vision pose when it arrives (as its log stamped it), so off the line at
// 0.5 s latency their J was mostly the pose's staleness (v·τ·sin θ), while the EKF puts each frame at its
// capture. J_at_capture_m2 has the same schemes with each pose at its capture time.
TEST_F(Cli, SimReportsTheSchemesJWithEachVisionPoseAtItsCaptureTimeBesideTheThesis) {
  const CommandResult r =
      run("sim --config " + config_ +
          " --start-lateral 0.3 --start-heading 5 --distance 8 --seed 1 --latency 0.5 --out " +
          (dir_ / "capture").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "capture" / "summary.json"));
  const auto &J = summary["J_m2"], &at_capture = summary["J_at_capture_m2"];
  ASSERT_EQ(at_capture.size(), 6u) << at_capture;
  EXPECT_FALSE(at_capture.contains("ekf"));
  for (const char* odometry_only : {"enc", "vel"})
    EXPECT_EQ(at_capture[odometry_only], J[odometry_only]);
  for (const char* lateral : {"enc_heading_lateral", "vel_heading_lateral"})
    EXPECT_LT(4 * at_capture[lateral].get<double>(), J[lateral].get<double>()) << lateral;
}

}  // namespace

namespace {

TEST_F(Cli, SimThesisPresetRunsTheCodeThatRanAndNamesIt) {
  // GIVEN --preset thesis and one overridden option
  const CommandResult r =
      run("sim --config " + config_ + " --preset thesis --distance 1 --out " + (dir_ / "preset").string());
  // THEN it runs to an end (a stop when the listing's estimator loses the runners is a result, exit 1),
  // with the thesis' estimator, controller, gains, camera and feedback, and the override honoured
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.err;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "preset" / "summary.json"));
  EXPECT_EQ(summary["preset"], "thesis");
  EXPECT_EQ(summary["estimator"], "thesis");
  EXPECT_EQ(summary["thesis_runner_pair_check"], false);  // every listing answer reached the spline
  EXPECT_EQ(summary["controller"], "thesis-spline");
  EXPECT_EQ(summary["feedback"], "vision");
  EXPECT_EQ(summary["camera"], "lab");
  EXPECT_EQ(summary["gains"]["kc"], 2);
  EXPECT_EQ(summary["gains"]["ki"], 1);
  EXPECT_EQ(summary["camera_rate_hz"], 2.0);
  EXPECT_LE(summary["distance_m"].get<double>(), 1.01);
  EXPECT_TRUE(summary["thesis_J_m2"].contains("enc_heading"));
  // …an option named on the command line wins over the preset
  ASSERT_NE(run("sim --config " + config_ + " --preset thesis --controller spline --distance 0.5 --out " +
                (dir_ / "override").string())
                .exit_code,
            2);
  const auto o = nlohmann::json::parse(read_text(dir_ / "override" / "summary.json"));
  EXPECT_EQ(o["controller"], "spline");
  EXPECT_EQ(o["estimator"], "thesis");
  // …and the default run says it is aumer's
  ASSERT_EQ(run("sim --config " + config_ + " --distance 0.5 --out " + (dir_ / "aumer").string()).exit_code,
            0);
  const auto aumer = nlohmann::json::parse(read_text(dir_ / "aumer" / "summary.json"));
  EXPECT_EQ(aumer["preset"], "aumer");
  EXPECT_FALSE(aumer.contains("thesis_runner_pair_check"));  // the default estimator has no such step
  // …and a run in which no frame gave a pose has no latency, not one of 0 s (researcher tryout)
  EXPECT_EQ(run("sim --config " + config_ + " --preset thesis --camera realistic --distance 0.5 --out " +
                (dir_ / "blind").string())
                .exit_code,
            1);
  const auto blind = nlohmann::json::parse(read_text(dir_ / "blind" / "summary.json"));
  // with the last frame's reason (the listing's plausibility step refused it)
  EXPECT_EQ(
      blind["failure"].get<std::string>().rfind("no pose: no camera frame gave an estimate (the last: ", 0),
      0u)
      << blind["failure"];
  EXPECT_TRUE(blind["capture_to_command_latency_s"]["mean"].is_null());
  EXPECT_TRUE(blind["capture_to_command_latency_s"]["max"].is_null());
  EXPECT_EQ(run("sim --config " + config_ + " --preset fast --out " + (dir_ / "x").string()).exit_code, 2);
}

TEST_F(Cli, SimTakesTheCamerasLookFromTheConfigUnlessNamed) {
  // GIVEN a config whose simulated camera is the thesis' lab
  const fs::path lab_config = dir_ / "lab.yaml";
  std::ofstream(lab_config) << "camera: {width: 320, height: 240, source: 'sim:lab'}\n";
  // THEN aumer sim drives in the lab, and --camera still wins
  ASSERT_EQ(
      run("sim --config " + lab_config.string() + " --distance 0.5 --out " + (dir_ / "l").string()).exit_code,
      0);
  EXPECT_EQ(nlohmann::json::parse(read_text(dir_ / "l" / "summary.json"))["camera"], "lab");
  ASSERT_EQ(run("sim --config " + lab_config.string() + " --camera realistic --distance 0.5 --out " +
                (dir_ / "r").string())
                .exit_code,
            0);
  EXPECT_EQ(nlohmann::json::parse(read_text(dir_ / "r" / "summary.json"))["camera"], "realistic");
  // …and a plain `sim` is the realistic camera
  ASSERT_EQ(run("sim --config " + config_ + " --distance 0.5 --out " + (dir_ / "d").string()).exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(read_text(dir_ / "d" / "summary.json"))["camera"], "realistic");
  // …and the console names the look it shows (an operator tryout on sim:lab read only "sim")
  const CommandResult console =
      run("console --config " + lab_config.string() + " --headless --clock sim --duration 0.1");
  ASSERT_EQ(console.exit_code, 0) << console.err;
  EXPECT_NE((console.out + console.err).find("camera sim:lab: rendered ceiling 320x240"), std::string::npos)
      << console.err;
}

// Researcher tryout: a config's control values were replaced by the options' defaults without a word. They
// hold unless an option names another; the sweep's jobs take them as well.
TEST_F(Cli, SimAndSweepTakeTheConfigsControlValuesUnlessNamed) {
  const fs::path tuned = dir_ / "tuned.yaml";
  std::ofstream(tuned)
      << "control: {speed_mps: 0.15, tension_m: 2.286, lookahead_m: 2.0, lateral_target_m: 0.1, "
         "controller: pure-pursuit, feedback: vision}\n";
  ASSERT_EQ(
      run("sim --config " + tuned.string() + " --distance 0.5 --out " + (dir_ / "c").string()).exit_code, 0);
  auto summary = nlohmann::json::parse(read_text(dir_ / "c" / "summary.json"));
  EXPECT_EQ(summary["speed_mps"], 0.15);
  EXPECT_EQ(summary["tension_m"], 2.286);
  EXPECT_EQ(summary["lookahead_m"], 2.0);
  EXPECT_EQ(summary["lateral_target_m"], 0.1);
  EXPECT_EQ(summary["controller"], "pure-pursuit");
  EXPECT_EQ(summary["feedback"], "vision");
  ASSERT_EQ(run("sim --config " + tuned.string() +
                " --tension 1.0 --controller spline --distance 0.5 --out " + (dir_ / "o").string())
                .exit_code,
            0);
  summary = nlohmann::json::parse(read_text(dir_ / "o" / "summary.json"));
  EXPECT_EQ(summary["tension_m"], 1.0) << "the option wins";
  EXPECT_EQ(summary["controller"], "spline");
  EXPECT_EQ(summary["lookahead_m"], 2.0);
  // The thesis preset is the thesis experiment, whatever the config's control values
  ASSERT_EQ(
      run("sim --config " + tuned.string() + " --preset thesis --distance 0.5 --out " + (dir_ / "t").string())
          .exit_code,
      0);
  summary = nlohmann::json::parse(read_text(dir_ / "t" / "summary.json"));
  EXPECT_EQ(summary["tension_m"], 1.524);
  EXPECT_EQ(summary["controller"], "thesis-spline");
  // A config's target at the wall is refused naming the key, not an option never given (review)
  const fs::path wall = dir_ / "wall.yaml";
  std::ofstream(wall) << "control: {lateral_target_m: 0.9}\n";
  const CommandResult at_wall =
      run("sim --config " + wall.string() + " --distance 0.5 --out " + (dir_ / "w").string());
  EXPECT_EQ(at_wall.exit_code, 2);
  EXPECT_NE(at_wall.err.find(wall.string() + ": control.lateral_target_m 0.9 puts the wheels at the wall"),
            std::string::npos)
      << at_wall.err;
  // The sweep's jobs state the config's values for what is not swept
  const CommandResult jobs = run("sweep --config " + tuned.string() + " --out " + (dir_ / "s").string() +
                                 " --seeds 1,2 --distance 0.5 --print-jobs");
  ASSERT_EQ(jobs.exit_code, 0) << jobs.err;
  EXPECT_NE(jobs.out.find("--tension 2.286 --lookahead 2 "), std::string::npos) << jobs.out;
  EXPECT_NE(jobs.out.find("--speed 0.15 "), std::string::npos) << jobs.out;
  EXPECT_NE(jobs.out.find("--feedback vision --controller pure-pursuit"), std::string::npos) << jobs.out;
}

// Researcher tryout: --speed 0.2 on a config whose vehicle tops out at 1.5 rad/s × 0.088 m = 0.132 m/s was
// accepted, drove as --speed 0.132 did (the engine caps the wheels) and summary.json said 0.2. Only the
// built-in 0.259 m/s was checked; the config's own control.speed_mps was held to its vehicle's.
TEST_F(Cli, SimAndSweepRefuseASpeedAboveTheConfigsTopSpeed) {
  const fs::path slow = dir_ / "slow.yaml";
  std::ofstream(slow) << "vehicle:\n  max_wheel_speed_radps: 1.5\ncontrol:\n  speed_mps: 0.12\n"
                         "  manual_speed_mps: 0.1\n";
  const std::string sim = "sim --config " + slow.string() + " --distance 0.3 --out ";
  // WHEN a run asks for more than the vehicle can do, by the option or by the thesis preset's 0.23 m/s
  for (const auto& [args, name] : {std::pair<std::string, std::string>{"--speed 0.2", "--speed 0.2 m/s"},
                                   {"--preset thesis", "--preset thesis's speed 0.23 m/s"}}) {
    const CommandResult r = run(sim + (dir_ / "fast").string() + " " + args);
    // THEN it is refused as bad usage, in one line naming the speed, the config and its top speed
    EXPECT_EQ(r.exit_code, 2) << args << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(
        r.err.find(name + " is above the top speed of the drive train in " + slow.string() + ", 0.132 m/s"),
        std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "fast" / "summary.json")) << args;
  }
  // AND the top speed itself runs, and is what the summary reports
  const CommandResult top = run(sim + (dir_ / "top").string() + " --speed 0.132");
  ASSERT_EQ(top.exit_code, 0) << top.err;
  EXPECT_EQ(nlohmann::json::parse(read_text(dir_ / "top" / "summary.json"))["speed_mps"], 0.132);
  // AND a config whose top speed is above the built-in vehicle's takes a speed up to its own (the option's
  // bound was the built-in 0.259 m/s, while the same speed in the config ran: integrator tryout)
  const fs::path fast = dir_ / "fast.yaml";
  std::ofstream(fast) << "vehicle:\n  max_wheel_speed_radps: 3.1\n";  // 0.273 m/s on the 0.088 m wheels
  const CommandResult faster = run("sim --config " + fast.string() + " --distance 0.3 --speed 0.27 --out " +
                                   (dir_ / "faster").string());
  EXPECT_EQ(faster.exit_code, 0) << faster.err;
  const CommandResult faster_sweep = run("sweep --config " + fast.string() + " --out " +
                                         (dir_ / "sw-fast").string() + " --speed 0.2,0.27 --print-jobs");
  EXPECT_EQ(faster_sweep.exit_code, 0) << faster_sweep.err;
  // AND a sweep refuses such a speed once, before any job, rather than a table of runs that drove slower
  for (const auto& [args, name] : {std::pair<std::string, std::string>{"--speed 0.1,0.2", "--speed 0.2 m/s"},
                                   {"--preset thesis", "--preset thesis's speed 0.23 m/s"}}) {
    const CommandResult r = run("sweep --config " + slow.string() + " --out " + (dir_ / "sw").string() + " " +
                                args + " --print-jobs");
    EXPECT_EQ(r.exit_code, 2) << args << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_NE(r.err.find("aumer sweep: " + name + " is above the top speed"), std::string::npos) << r.err;
  }
}

// Researcher tryout: --lookahead 0.1, 0.3, 0.6, 1.0 and 1.2 gave byte-identical trajectories at tension 1.524
// m (the spline's law raises L to 1.44 m, control::damped_lookahead_m) while each summary, and each sweep
// row, recorded the look-ahead asked: a table or heatmap over them showed differences that never ran.
TEST_F(Cli, SimRecordsTheLookAheadThatSteeredBesideTheOneAsked) {
  const std::string sim = "sim --config " + config_ + " --distance 0.5 --tension 1.524 ";
  auto summary_of = [&](const std::string& args, const std::string& name) {
    const CommandResult r = run(sim + args + " --out " + (dir_ / name).string());
    EXPECT_EQ(r.exit_code, 0) << args << r.err;
    return nlohmann::json::parse(read_text(dir_ / name / "summary.json"));
  };
  const auto short_l = summary_of("--lookahead 0.1", "l01");
  const auto thesis_l = summary_of("--lookahead 1.2", "l12");
  const auto long_l = summary_of("--lookahead 2", "l2");
  const auto pursuit = summary_of("--lookahead 0.3 --controller pure-pursuit", "pp");
  // THEN both look-aheads under 1.44 m ran the same, and their summaries say so beside what was asked
  EXPECT_EQ(read_text(dir_ / "l01" / "trajectory.csv"), read_text(dir_ / "l12" / "trajectory.csv"));
  EXPECT_EQ(short_l["lookahead_m"], 0.1);
  EXPECT_EQ(thesis_l["lookahead_m"], 1.2);
  const double damped_m = 1.524 * (1 + std::sqrt(6.0) * 0.75) / 3;  // ζ = 0.75 (README)
  EXPECT_NEAR(short_l["steering_lookahead_m"].get<double>(), damped_m, 1e-5)
      << short_l["steering_lookahead_m"];
  EXPECT_EQ(short_l["steering_lookahead_m"], thesis_l["steering_lookahead_m"]);
  // AND a longer one, and pure pursuit's (which takes its look-ahead as given), steer as asked
  EXPECT_EQ(long_l["steering_lookahead_m"], 2.0);
  EXPECT_EQ(pursuit["steering_lookahead_m"], 0.3);
}

// GIVEN a camera faster than the 100 Hz control loop THEN the frames dropped are counted over the run, as the
// frames taken are: together no more than the camera captured in its duration (researcher tryout: the count
// went on over the shutdown's braking, 464 frames and 542 dropped of the 932 captured in 4.66 s).
TEST_F(Cli, SimCountsTheFramesDroppedOverTheRunAlone) {
  const CommandResult r =
      run("sim --config " + config_ + " --distance 1 --camera-rate 200 --latency 0.01 --out " +
          (dir_ / "fast").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "fast" / "summary.json"));
  const double frames = summary["frames"].get<double>(), dropped = summary["frames_dropped"].get<double>();
  EXPECT_GT(dropped, 0.3 * frames) << "a camera at twice the loop's rate: about one in two dropped";
  EXPECT_LE(frames + dropped, 200 * summary["duration_s"].get<double>() + 2) << summary.dump();
}

TEST_F(Cli, SimThesisPresetDrivesTheWholeExperiment) {
  // GIVEN the thesis experiment as it ran, with nothing overridden: 13.2 m at 0.23 m/s
  const CommandResult r =
      run("sim --config " + config_ + " --preset thesis --out " + (dir_ / "full").string());
  // THEN it completes, and its summary names the preset, on poses the listing's estimator gave
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "full" / "summary.json"));
  EXPECT_EQ(summary["preset"], "thesis");
  EXPECT_FALSE(summary["failed"].get<bool>());
  EXPECT_NEAR(summary["distance_m"].get<double>(), 13.2, 0.01);
  EXPECT_GT(summary["vision_ok_fraction"].get<double>(), 0.5);
  EXPECT_LT(summary["max_abs_heading_deg"].get<double>(), 20.0);
}

TEST_F(Cli, PlotWritesTheFiguresOfASimRun) {
  const fs::path run_dir = dir_ / "run";
  ASSERT_EQ(run("sim --config " + config_ + " --distance 2 --start-lateral 0.1 --out " + run_dir.string())
                .exit_code,
            0);
  const auto summary = nlohmann::json::parse(read_text(run_dir / "summary.json"));
  EXPECT_TRUE(summary["J_m2"].contains("ekf"));
  EXPECT_GT(summary["capture_to_command_latency_s"]["mean"].get<double>(), 0.0);
  ASSERT_EQ(run("plot " + run_dir.string()).exit_code, 0);
  for (const char* png : {"trajectory.png", "heading.png"}) {
    const cv::Mat image = cv::imread((run_dir / png).string());
    ASSERT_FALSE(image.empty()) << png;
    EXPECT_GT(image.cols, 500);
  }
  EXPECT_EQ(run("plot " + (dir_ / "nothing-here").string()).exit_code, 2);
  EXPECT_EQ(run("sim --config " + config_ + " --controller magic --out " + run_dir.string()).exit_code, 2);
  // A file cut mid-row (a run killed while writing) plots without its cut last row, saying so (a CLI audit:
  // the whole run was refused); a row cut before the end, and rows without a true pose, are refused, naming
  // the line (they gave "ok": true); so is a file without the columns it plots by.
  const std::string whole = read_text(run_dir / "trajectory.csv");
  fs::create_directories(dir_ / "cut");
  std::ofstream(dir_ / "cut" / "trajectory.csv") << whole.substr(0, whole.size() / 2 + 7);
  CommandResult r = run("plot " + (dir_ / "cut").string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("the last row is cut short"), std::string::npos) << r.err;
  const std::size_t middle = whole.find('\n', whole.size() / 2);
  std::ofstream(dir_ / "cut" / "trajectory.csv") << whole.substr(0, middle - 9) + whole.substr(middle);
  r = run("plot " + (dir_ / "cut").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.err.find("columns (a cut-off file?)") != std::string::npos ||
              r.err.find("is not a number") != std::string::npos)
      << r.err;
  std::ofstream(dir_ / "cut" / "trajectory.csv") << "garbage\n";
  r = run("plot " + (dir_ / "cut").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("its header has no column 'y_true_m'"), std::string::npos) << r.err;
  fs::create_directories(dir_ / "nan");
  {
    std::ofstream nan_rows(dir_ / "nan" / "trajectory.csv");
    nan_rows << whole.substr(0, whole.find('\n') + 1);
    const std::size_t columns = std::count(whole.begin(), whole.begin() + whole.find('\n'), ',') + 1;
    for (int i = 0; i < 20; ++i) {
      for (std::size_t c = 0; c < columns; ++c)
        nan_rows << (c ? ",nan" : "nan");
      nan_rows << "\n";
    }
  }
  r = run("plot " + (dir_ / "nan").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("has no rows with a finite true pose"), std::string::npos) << r.err;
}

// Researcher tryout: the plot of a run along −Y (--start-heading 180) said ok and drew nothing useful: its
// along-corridor axis ran from the first row to the last, so from 0 to −2 m it read 0.0 throughout with the
// curves off the chart, and the heading near ±180° was drawn as vertical strokes at every wrap.
TEST_F(Cli, PlotFitsARunAlongMinusYAndDrawsItsHeadingWithoutWrapJumps) {
  const fs::path back = dir_ / "back";
  // GIVEN a run set down facing back along the corridor: it drives 2 m along −Y (and ends there, exit 1)
  ASSERT_EQ(
      run("sim --config " + config_ + " --distance 2 --start-heading 180 --out " + back.string()).exit_code,
      1);
  ASSERT_EQ(run("plot " + back.string()).exit_code, 0);
  // …and its true pose alone (t_s, x_true_m, y_true_m, heading_true_deg: the first four columns), so that the
  // true series is the only ink inside the chart's frame (1000 × 520: left 80, right 20, top 40, bottom 50),
  // left of the legend (from x = 750); the true heading wraps between 180° and −179.9°
  const fs::path truth = dir_ / "truth";
  fs::create_directories(truth);
  {
    std::stringstream rows(read_text(back / "trajectory.csv"));
    std::ofstream csv(truth / "trajectory.csv");
    for (std::string row; std::getline(rows, row);) {
      std::size_t end = 0;
      for (int comma = 0; comma < 4; ++comma)
        end = row.find(',', end) + 1;
      csv << row.substr(0, end - 1) << "\n";
    }
  }
  ASSERT_EQ(run("plot " + truth.string()).exit_code, 0);
  for (const char* png : {"trajectory.png", "heading.png"}) {
    const cv::Mat image = cv::imread((truth / png).string());
    ASSERT_FALSE(image.empty()) << png;
    int x_min = image.cols, x_max = -1, tallest_column_px = 0;
    for (int x = 82; x < 740; ++x) {
      int y_min = image.rows, y_max = -1;
      for (int y = 42; y < 468; ++y) {
        const cv::Vec3b bgr = image.at<cv::Vec3b>(y, x);
        if (bgr[0] < 80 && bgr[1] < 80 && bgr[2] < 80) y_min = std::min(y_min, y), y_max = std::max(y_max, y);
      }
      if (y_max < 0) continue;
      x_min = std::min(x_min, x), x_max = std::max(x_max, x);
      tallest_column_px = std::max(tallest_column_px, y_max - y_min);
    }
    // THEN the run spans the chart's width, whichever way it went
    EXPECT_GT(x_max - x_min, 600) << png << ": the true series spans x " << x_min << " to " << x_max;
    // AND no column holds a stroke across a quarter of its height (a wrap drawn as a jump of 360°)
    EXPECT_LT(tallest_column_px, 106) << png;
  }
}

}  // namespace

namespace {

std::vector<std::map<std::string, std::string>> read_csv(const fs::path& path) {
  std::ifstream file(path);
  std::string line;
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream stream(text);
    for (std::string cell; std::getline(stream, cell, ',');)
      cells.push_back(cell);
    return cells;
  };
  if (std::getline(file, line)) header = split(line);
  while (std::getline(file, line)) {
    const auto cells = split(line);
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size() && i < cells.size(); ++i)
      row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

// --auto in a session that never had a pose said nothing and ended "ok" (integrator tryout: a camera that saw
// no runners, 61 frames, none answered). A camera turned 90° sees the runners across its view.
TEST_F(Cli, HeadlessAutoThatNeverStartsSaysWhyAndIsNoSession) {
  const fs::path config = dir_ / "sideways.yaml";
  std::ofstream(config) << "mount:\n  pan_deg: 90\n";
  const CommandResult r =
      run("console --headless --clock sim --auto --duration 3 --config " + config.string());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const std::string why = "--auto: autonomous driving never started: no pose: ";
  EXPECT_NE(r.err.find("aumer console: " + why), std::string::npos) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_FALSE(summary["ok"].get<bool>());
  EXPECT_FALSE(summary["ran_auto"].get<bool>());
  EXPECT_EQ(summary["error"].get<std::string>().rfind(why, 0), 0u) << summary["error"];
  EXPECT_NE(summary["error"].get<std::string>().find("(the last: "), std::string::npos) << summary["error"];
  // A session too short for a pose to have its chance says so, and is not failed for it
  const CommandResult brief =
      run("console --headless --clock sim --auto --duration 0.5 --config " + config.string());
  EXPECT_EQ(brief.exit_code, 0) << brief.err;
  EXPECT_NE(brief.err.find("--auto: autonomous driving had not started when the session ended after "),
            std::string::npos)
      << brief.err;
  // A Start the engine refused is no start either, and says why (review: it ended "ok")
  const fs::path motors_off = dir_ / "motors-off.txt";
  std::ofstream(motors_off) << "0 motors off\n";
  const CommandResult refused =
      run("console --headless --clock sim --auto --duration 3 --script " + motors_off.string());
  EXPECT_EQ(refused.exit_code, 1) << refused.err;
  EXPECT_NE(refused.out.find("--auto: autonomous driving never started: Start was refused: the motors are "
                             "disabled"),
            std::string::npos)
      << refused.out;
  // A Stop before the pose came cancels --auto (review: it started anyway, once the pose arrived)
  const fs::path stop = dir_ / "stop.txt";
  std::ofstream(stop) << "0 stop\n";
  const CommandResult stopped =
      run("console --headless --clock sim --auto --duration 3 --script " + stop.string());
  EXPECT_EQ(stopped.exit_code, 0) << stopped.err;
  EXPECT_FALSE(nlohmann::json::parse(stopped.out)["ran_auto"].get<bool>()) << stopped.err;
  EXPECT_EQ(stopped.err.find("autonomous: started"), std::string::npos) << stopped.err;
  // A camera that sends nothing is named once, as that, not again as a pose that never came
  const fs::path late = dir_ / "late.yaml";
  std::ofstream(late) << "camera: {latency_s: 5}\n";
  const CommandResult silent =
      run("console --headless --clock sim --auto --duration 3 --config " + late.string());
  EXPECT_EQ(silent.exit_code, 1);
  EXPECT_NE(silent.err.find("no frame arrived in"), std::string::npos) << silent.err;
  EXPECT_EQ(silent.err.find("--auto"), std::string::npos) << silent.err;
}

// Integrator tryout: on the simulated clock a script without a quit ran for ever at full load ("2 stop": 1083
// simulated seconds until killed), as the check took any script for one that quits.
TEST_F(Cli, ASimulatedClockConsoleRefusesAScriptThatNeverQuits) {
  const fs::path script = dir_ / "stop.txt";
  std::ofstream(script) << "2 stop\n";
  const CommandResult r = run("console --headless --clock sim --script " + script.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--clock sim runs as fast as it can; give --duration or a --script that quits (" +
                       script.string() + " has no quit step)"),
            std::string::npos)
      << r.err;
  // AND with a duration it runs (the script need not quit then)
  EXPECT_EQ(run("console --headless --clock sim --duration 2.5 --script " + script.string()).exit_code, 0);
}

TEST_F(Cli, HeadlessConsoleFollowsAScriptAndLogsEveryStep) {
  const fs::path script = dir_ / "drive.txt";
  std::ofstream(script) << "# hold Up for a second, then autonomous, then Stop\n"
                           "1.0 key-hold up 1.0\n"
                           "2.5 start\n"
                           "4.0 stop\n"
                           "4.5 quit\n";
  const fs::path log = dir_ / "log";
  // On the simulated clock: every step of the 4.5 simulated seconds is there, however busy the machine.
  const CommandResult r =
      run("console --headless --clock sim --script " + script.string() + " --log " + log.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_TRUE(summary["ok"].get<bool>());
  EXPECT_TRUE(summary["ran_auto"].get<bool>());
  EXPECT_EQ(summary["aumer"], aumer::app::version());
  const auto rows = read_csv(log / "session.csv");
  // 4.5 s at 100 Hz, one row per step, the shutdown's, and the steps that brake the wheels to rest after it
  // (the Stop at 4.0 s has not quite stopped them by 4.5 s).
  ASSERT_GE(rows.size(), 451u);
  ASSERT_LE(rows.size(), 451u + 300u);
  EXPECT_EQ(rows.back().at("mode"), "manual");
  EXPECT_EQ(std::stod(rows.back().at("cmd_v_mps")), 0.0);
  // One row an instant (operator tryout: the shutdown's snapshot repeated the last step's row)
  for (std::size_t i = 1; i < rows.size(); ++i)
    EXPECT_GT(std::stod(rows[i].at("t_s")), std::stod(rows[i - 1].at("t_s"))) << "row " << i;
  double forward_from = 1e9, forward_to = -1, auto_from = 1e9, auto_to = -1;
  int after_stop_moving = 0;
  for (const auto& row : rows) {
    const double t = std::stod(row.at("t_s")), v = std::stod(row.at("cmd_v_mps"));
    if (row.at("mode") == "manual" && v > 0.15) {
      forward_from = std::min(forward_from, t);
      forward_to = std::max(forward_to, t);
    }
    if (row.at("mode") == "auto") {
      auto_from = std::min(auto_from, t);
      auto_to = std::max(auto_to, t);
    }
    if (t > 4.1 && v != 0.0) ++after_stop_moving;
    EXPECT_TRUE(row.at("mode") == "manual" || row.at("mode") == "auto");
  }
  EXPECT_GT(forward_to - forward_from, 0.8) << "the held Up arrow commands forward speed for about a second";
  EXPECT_LT(forward_to - forward_from, 1.2);
  EXPECT_GT(auto_to - auto_from, 1.2) << "Start at 2.5 s, Stop at 4.0 s";
  EXPECT_EQ(after_stop_moving, 0) << "Stop returns to manual with the robot stopped";
  const std::string mcap = read_text(log / "session.mcap");
  EXPECT_NE(mcap.find("shutting down: stopped, motors off"), std::string::npos) << "the quit is an event";
  EXPECT_EQ(mcap.substr(0, 8), std::string("\x89MCAP0\r\n", 8));
  EXPECT_EQ(mcap.substr(mcap.size() - 8), std::string("\x89MCAP0\r\n", 8));
}

// Researcher tryout: a second session given the same --log replaced the first's files without a word, and a
// --log that could not be opened left stdout empty. It is refused with the summary line, the first log kept.
TEST_F(Cli, ASecondSessionIntoAFolderHoldingALogIsRefusedAndTheLogKept) {
  const fs::path log = dir_ / "log";
  ASSERT_EQ(run("console --headless --clock sim --duration 1 --log " + log.string()).exit_code, 0);
  const std::string first_csv = read_text(log / "session.csv"), first_mcap = read_text(log / "session.mcap");
  const CommandResult again = run("console --headless --clock sim --duration 2 --log " + log.string());
  EXPECT_EQ(again.exit_code, 2);
  const auto summary = nlohmann::json::parse(again.out);
  EXPECT_FALSE(summary["ok"].get<bool>());
  EXPECT_NE(summary["error"].get<std::string>().find("already holds a session's log"), std::string::npos)
      << summary;
  EXPECT_EQ(read_text(log / "session.csv"), first_csv);
  EXPECT_EQ(read_text(log / "session.mcap"), first_mcap);
}

// Review: with the thesis' gains (Kc 2, Ki 1) a wheel slows for seconds after a Stop, and a check of wheels
// turning with no command read that as a runaway ("cut the motor power", the session not ok). An ordinary
// Stop, by hand with either gains, is no such thing.
TEST_F(Cli, AStopWithTheThesisGainsIsNoRunaway) {
  const fs::path script = dir_ / "stop.txt";
  std::ofstream(script) << "0.5 pointer-hold 0.25 0 2.9\n3.5 stop\n";
  for (const char* gains : {"thesis", "aumer"}) {
    const fs::path config = dir_ / (std::string(gains) + ".yaml");
    std::ofstream(config) << "motor_board: {gains: " << gains << "}\n";
    const CommandResult r = run("console --headless --clock sim --duration 12 --config " + config.string() +
                                " --script " + script.string());
    EXPECT_EQ(r.err.find("with no command"), std::string::npos) << gains << ": " << r.err;
    const auto summary = nlohmann::json::parse(r.out);
    EXPECT_TRUE(summary["ok"].get<bool>()) << gains << ": " << summary;
  }
}

// Integrator tryout: a folder of one still image as the camera (a frozen camera, as a stalled driver handing
// out its last buffer) had every frame taken as a fresh pose: the robot turned 26° on its encoders while the
// estimate stayed put, "tracking". The same picture while the wheels move is no pose; standing, it is.
TEST_F(Cli, AFrozenCameraGivesNoPoseOnceTheWheelsMove) {
  const fs::path rendered = dir_ / "rendered", still = dir_ / "still";
  ASSERT_EQ(run("render --out " + rendered.string() + " --count 1 --seed 3").exit_code, 0);
  fs::create_directories(still);
  for (int i = 0; i < 150; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%04d.png", i);
    fs::copy_file(rendered / "realistic_0000.png", still / name);
  }
  const fs::path config = dir_ / "still.yaml";
  std::ofstream(config) << "camera: {source: 'file:" << still.string() << "'}\n";
  const fs::path script = dir_ / "drive.txt";
  std::ofstream(script) << "1.0 key-hold up 2.0\n";
  // On the real clock (a file camera): the drive is 2 s at 0.2 m/s, the 5 cm passed after a quarter second.
  const CommandResult standing = run("console --headless --duration 3 --config " + config.string());
  EXPECT_EQ(standing.err.find("camera frozen"), std::string::npos) << "standing still: " << standing.err;
  const CommandResult driven =
      run("console --headless --duration 4 --config " + config.string() + " --script " + script.string());
  const std::size_t said = driven.err.find("aumer console: vision: no pose taken: camera frozen: ");
  ASSERT_NE(said, std::string::npos) << driven.err;
  EXPECT_NE(driven.err.find("frames of the same picture while the wheels moved 0.0", said), std::string::npos)
      << "said as the wheels passed 5 cm: " << driven.err;
  EXPECT_EQ(driven.err.find("camera: the pictures change again"), std::string::npos)
      << "never: " << driven.err;
  const auto summary = nlohmann::json::parse(driven.out);
  EXPECT_LT(summary["frames_taken"].get<int>(), summary["frames"].get<int>() / 2) << summary;
}

// Operator tryout: a full disk under the session log was said only when the session ended. It is an event
// (headless: on stderr) as the log finds it, once, and the summary is not "ok". (On the simulated clock the
// engine runs ahead of the log's thread: when it comes is that thread's; SessionLog.AWriteThatFailsIsSaid…
// checks it comes during the session.)
TEST_F(Cli, ASessionLogThatCannotBeWrittenIsSaidDuringTheSession) {
  const fs::path log = dir_ / "full";
  fs::create_directories(log);
  fs::create_symlink("/dev/full", log / "session.mcap");  // every write: no space left on device
  const CommandResult r = run("console --headless --clock sim --duration 3 --log " + log.string());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const std::string said =
      "aumer console: session log: " + (log / "session.mcap").string() +
      ": not all of it could be written (a full disk or a lost device): the log is not the "
      "whole session from here\n";
  const std::size_t at = r.err.find(said);
  ASSERT_NE(at, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(said, at + 1), std::string::npos) << "once: " << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_FALSE(summary["ok"].get<bool>());
  EXPECT_NE(summary["error"].get<std::string>().find("the session log is incomplete"), std::string::npos);
  EXPECT_GT(read_csv(log / "session.csv").size(), 250u) << "the CSV, on a disk with room, is whole";
}

// Integrator tryout: the quit sent <S0000> and <E0> together, and <E0> opens the bridges, so a robot quit
// while driving coasted on (0.23 m in 2.3 s from 0.3 m/s) where a Stop brakes it. The shutdown now brakes
// to rest, then turns the motors off.
TEST_F(Cli, AQuitWhileDrivingBrakesTheWheelsToRestBeforeTheMotorsGoOff) {
  const fs::path script = dir_ / "quit.txt";
  std::ofstream(script) << "1.0 key-hold up 3.0\n"
                           "2.5 quit\n";
  const fs::path log = dir_ / "log";
  const CommandResult r =
      run("console --headless --clock sim --script " + script.string() + " --log " + log.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["stalls"], 0) << "the braking steps are steps like any other: no stall";
  EXPECT_EQ(summary["longest_step_gap_ms"], 10.0);
  const auto rows = read_csv(log / "session.csv");
  ASSERT_GT(rows.size(), 250u);
  double y_at_quit = NAN, speed_at_quit = 0;
  for (const auto& row : rows) {
    const double t = std::stod(row.at("t_s"));
    if (t < 2.5) {
      y_at_quit = std::stod(row.at("y_m"));
      speed_at_quit = std::stod(row.at("left_speed_radps"));
    } else {
      EXPECT_EQ(std::stod(row.at("cmd_v_mps")), 0.0) << "at " << t << " s, after the quit";
    }
  }
  ASSERT_GT(speed_at_quit, 1.0) << "the quit comes while the robot drives";
  const auto& last = rows.back();
  EXPECT_LE(std::abs(std::stod(last.at("left_speed_radps"))), 0.01) << "the last row is the wheels at rest";
  EXPECT_LE(std::abs(std::stod(last.at("right_speed_radps"))), 0.01);
  const double braked_s = std::stod(last.at("t_s")) - 2.5;
  EXPECT_GT(braked_s, 0.1);
  EXPECT_LT(braked_s, 3.0);
  EXPECT_LT(std::stod(last.at("y_m")) - y_at_quit, 0.1) << "braked, not coasting";
  EXPECT_NE(r.err.find("aumer console: shutting down: stopped, motors off"), std::string::npos)
      << "the shutdown's events go to stderr too:\n"
      << r.err;
}

// With the link down at the quit, nothing would say when the wheels stop, and <E0> reaching a board that only
// cannot be heard would let them coast: zero speed, then its watchdog brakes; the event says so.
TEST_F(Cli, AQuitWithTheLinkDownLeavesTheBrakingToTheBoardsWatchdog) {
  const fs::path script = dir_ / "quit.txt";
  std::ofstream(script) << "1.0 key-hold up 3.0\n"
                           "1.5 cut-link on\n"
                           "2.5 quit\n";
  const CommandResult r = run("console --headless --clock sim --script " + script.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("motor board link lost"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("shutting down: stopped; motors left on to the board's watchdog"), std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("motors off"), std::string::npos) << r.err;
}

// Integrator tryout: a hang-up (the terminal or SSH session gone) killed the console outright (exit 129, no
// summary, the board's watchdog left to stop the robot). It is a quit like SIGTERM now.
TEST_F(Cli, AHangUpEndsTheConsoleLikeAQuit) {
  const fs::path script = dir_ / "long.txt";
  std::ofstream(script) << "0.5 key-hold up 3000\n";
  const fs::path out = dir_ / "out.txt", err = dir_ / "err.txt", log = dir_ / "log";
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const int out_fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err_fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out_fd, 1);
    ::dup2(err_fd, 2);
    ::signal(SIGHUP, SIG_DFL);
    // A bound it never reaches (a simulated clock needs one): the hang-up ends it.
    ::execl(AUMER_BINARY, AUMER_BINARY, "console", "--headless", "--clock", "sim", "--duration", "4000",
            "--script", script.c_str(), "--log", log.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Once it drives: a few simulated seconds in its log (a hang guard of 60 s, not a timing assertion).
  const auto logged_bytes = [&] {
    std::error_code ec;
    const auto size = fs::file_size(log / "session.csv", ec);
    return ec ? 0 : size;
  };
  for (int i = 0; i < 6000 && logged_bytes() < 100000; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ::kill(child, SIGHUP);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 0) << read_text(err);
  const auto summary = nlohmann::json::parse(read_text(out));
  EXPECT_TRUE(summary["ok"].get<bool>());
  EXPECT_NE(read_text(err).find("shutting down: stopped, motors off"), std::string::npos) << read_text(err);
}

TEST_F(Cli, ConsoleWithoutADisplaySaysSoInOneLine) {
  const fs::path err = dir_ / "nodisplay.txt";
  const int status = std::system(
      ("env -u DISPLAY -u WAYLAND_DISPLAY " + std::string(AUMER_BINARY) + " console 2>" + err.string())
          .c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string text = read_text(err);
  EXPECT_NE(text.find("no display"), std::string::npos) << text;
  EXPECT_NE(text.find("--headless"), std::string::npos) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_EQ(run("console --headless --script /nonexistent.txt").exit_code, 2);
  std::ofstream(dir_ / "bad.yaml") << "motor_board: {port: COM3}\n";
  const CommandResult bad = run("console --headless --config " + (dir_ / "bad.yaml").string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("motor_board.port"), std::string::npos) << bad.err;
}

// Shell that waits (at most 60 s) until `csv` holds more than `rows` rows in autonomous mode.
std::string wait_for_auto_rows(const fs::path& csv, int rows) {
  return "for i in $(seq 600); do [ \"$(grep -c ',auto,' " + csv.string() + " 2>/dev/null)\" -gt " +
         std::to_string(rows) + " ] 2>/dev/null && break; sleep 0.1; done; ";
}

// X's default auto-repeat (first repeat after 660 ms, longer than the 0.5 s lease): the window's key state
// carries the hold over the gap, so a held arrow never dips to zero; the mouse-only drive control drives
// while held and stops on release.
// Operator tryout: Stop with an arrow held (or the mouse drive held) stopped one row, then drove on with the
// next auto-repeat; headless, focus-lost did nothing while the script's key repeated. Both hold until the
// input is let go and pressed again.
TEST_F(Cli, StopAndFocusLossWinOverAHeldInputUntilItIsLetGo) {
  const fs::path script = dir_ / "stop.txt";
  std::ofstream(script) << "1.0 key-hold up 3.0\n"
                           "2.0 stop\n"
                           "4.5 key-hold up 1.0\n"  // pressed again: drives
                           "6.0 key-hold up 3.0\n"
                           "7.0 focus-lost\n"
                           "10.0 pointer-hold 0.15 0 2.0\n"
                           "11.0 stop\n"
                           "11.3 stop\n"  // a second Stop keeps it held (review)
                           "12.5 quit\n";
  const fs::path log = dir_ / "stop";
  const CommandResult r =
      run("console --headless --clock sim --script " + script.string() + " --log " + log.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int before = 0, after_stop = 0, again = 0, after_focus = 0, after_pointer_stop = 0;
  for (const auto& row : read_csv(log / "session.csv")) {
    const double t = std::stod(row.at("t_s")), v = std::stod(row.at("cmd_v_mps"));
    before += t > 1.1 && t < 1.9 && v > 0.1;
    after_stop += t > 2.1 && t < 4.0 && v != 0.0;
    again += t > 4.6 && t < 5.4 && v > 0.1;
    after_focus += t > 7.1 && t < 9.0 && v != 0.0;
    after_pointer_stop += t > 11.1 && t < 12.0 && v != 0.0;
  }
  EXPECT_GT(before, 50);
  EXPECT_EQ(after_stop, 0) << "Stop holds while Up is held";
  EXPECT_GT(again, 50) << "released and pressed again, Up drives";
  EXPECT_EQ(after_focus, 0) << "focus lost: stopped while Up is held";
  EXPECT_EQ(after_pointer_stop, 0) << "Stop holds while the mouse drive is held";
}

TEST_F(Cli, HeldKeysWithXDefaultsAndTheMouseDriveNeverDipAndStopOnRelease) {
  const fs::path script = dir_ / "hold.txt";
  std::ofstream(script) << "1.0 key-hold-x up 2.0\n"
                           "4.0 pointer-hold 0.15 0.3 1.5\n"
                           "6.5 quit\n";
  const fs::path log = dir_ / "hold";
  const CommandResult r =
      run("console --headless --clock sim --script " + script.string() + " --log " + log.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int dips = 0, held_rows = 0, pointer_rows = 0, after_release_moving = 0;
  for (const auto& row : read_csv(log / "session.csv")) {
    const double t = std::stod(row.at("t_s")), v = std::stod(row.at("cmd_v_mps"));
    const double w = std::stod(row.at("cmd_omega_radps"));
    if (t > 1.05 && t < 2.95) {
      ++held_rows;
      dips += v < 0.15;
    }
    if (t > 4.05 && t < 5.45) pointer_rows += std::abs(v - 0.15) < 1e-6 && std::abs(w - 0.3) < 1e-6;
    if (t > 5.6) after_release_moving += v != 0.0;
  }
  EXPECT_GT(held_rows, 180);
  EXPECT_EQ(dips, 0) << "no dip before X's auto-repeat starts at 660 ms";
  EXPECT_GT(pointer_rows, 130) << "the mouse drive control drives at its sliders' speed and turn";
  EXPECT_EQ(after_release_moving, 0) << "released: stopped";
}

// A camera that cannot be opened is one error naming the source and the key to change, never an "ok" run with
// no frames; for scripts, the summary line is an "ok": false naming it (tryout: stdout was empty).
// Operator tryout: a camera that delivered nothing without a fault (there, a replayed log whose frames were
// never due) ended "ok". Here a simulated camera with 5 s of latency in a 3 s session.
TEST_F(Cli, HeadlessConsoleThatSawNoFrameIsNotOk) {
  const fs::path config = dir_ / "late_camera.yaml";
  std::ofstream(config) << "camera: {latency_s: 5}\n";
  const CommandResult r = run("console --headless --clock sim --duration 3 --config " + config.string());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary.at("ok"), false) << r.out;
  EXPECT_EQ(summary.at("frames"), 0);
  // 3 s, and the shutdown's wait for telemetry after the stop (at rest: its first frames past the brake).
  EXPECT_NE(summary.at("error").get<std::string>().find("no frame arrived in 3."), std::string::npos)
      << r.out;
  EXPECT_NE(summary.at("error").get<std::string>().find(" s from sim: rendered ceiling"), std::string::npos)
      << r.out;
}

TEST_F(Cli, HeadlessConsoleWithACameraThatCannotOpenSaysSo) {
  for (const std::string source : {"file:/nonexistent/ceiling.avi", "v4l2:/dev/video-none"}) {
    const fs::path config = dir_ / "badcam.yaml";
    std::ofstream(config) << "camera: {source: \"" << source << "\"}\n";
    const CommandResult r = run("console --headless --auto --duration 5 --config " + config.string());
    EXPECT_EQ(r.exit_code, 1) << source << ": " << r.err;
    EXPECT_NE(r.err.find("camera " + source), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(camera.source in " + config.string() + ")"), std::string::npos) << r.err;
    const auto summary = nlohmann::json::parse(r.out);
    EXPECT_EQ(summary.at("ok"), false) << r.out;
    EXPECT_NE(summary.at("error").get<std::string>().find(source), std::string::npos) << r.out;
  }
}

// Operator tryout: a config with neither the camera nor the board there (camera.source v4l2:/dev/video7,
// motor_board.port /dev/ttyUSB9) named only the board, headless; once it was plugged in, the next start named
// the camera. One start names both.
TEST_F(Cli, HeadlessConsoleWithNeitherDeviceThereNamesBoth) {
  const fs::path config = dir_ / "neither.yaml";
  std::ofstream(config) << "camera: {source: \"v4l2:/dev/video-none\"}\n"
                        << "motor_board: {port: /nonexistent/ttyUSB9}\n";
  const CommandResult r = run("console --headless --duration 2 --config " + config.string());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary.at("ok"), false) << r.out;
  const std::string error = summary.at("error").get<std::string>();
  EXPECT_NE(error.find("motor board: /nonexistent/ttyUSB9"), std::string::npos) << error;
  EXPECT_NE(error.find("(motor_board.port in " + config.string() + ")"), std::string::npos) << error;
  EXPECT_NE(error.find("camera v4l2:/dev/video-none"), std::string::npos) << error;
  EXPECT_NE(error.find("(camera.source in " + config.string() + ")"), std::string::npos) << error;
}

// Operator tryout: motor_board.port: /dev/tty (the terminal the console runs in) was taken for the board: the
// host's frames were written onto the operator's terminal and it was left raw at 9600 baud, no echo, no line
// editing, after the console ended. The terminal aumer runs in, by either name, is refused and left alone.
TEST_F(Cli, TheTerminalTheConsoleRunsInIsRefusedAsTheMotorBoardAndLeftAsItWas) {
  fs::create_directories(dir_ / "frames");
  cv::imwrite((dir_ / "frames" / "0.png").string(),
              aumer::sim::render_ceiling({}, {}, aumer::sim::CeilingScene::corridor(),
                                         aumer::sim::SensorEffects::clean()));
  const fs::path config = dir_ / "own_terminal.yaml";
  // Review: by its name with the output elsewhere (`aumer console … >log 2>&1 </dev/null &` from that
  // terminal), the pty is only the controlling terminal, and was taken.
  for (const int mode : {0, 1, 2}) {
    const bool by_its_name = mode > 0, stdio_on_it = mode < 2;
    const fs::path output = dir_ / "own_terminal_output.txt";
    int master = -1, slave = -1;
    char name[256] = {};
    ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0) << std::strerror(errno);
    const std::string port = by_its_name ? std::string(name) : "/dev/tty";
    std::ofstream(config) << "camera: {source: \"file:" << (dir_ / "frames").string() << "\"}\n"
                          << "motor_board: {port: " << port << "}\n";
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {  // the pty as the controlling terminal and stdio, as a console started from a terminal
      ::setsid();
      if (::ioctl(slave, TIOCSCTTY, 0) != 0) ::_exit(120);
      if (stdio_on_it) {
        ::dup2(slave, 0), ::dup2(slave, 1), ::dup2(slave, 2);
      } else {
        const int nothing = ::open("/dev/null", O_RDONLY);
        const int file = ::open(output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        ::dup2(nothing, 0), ::dup2(file, 1), ::dup2(file, 2);
      }
      ::close(slave);
      ::close(master);
      ::execl(AUMER_BINARY, AUMER_BINARY, "console", "--headless", "--duration", "2", "--config",
              config.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(slave);  // the child's now: its end, closed with it
    std::string seen;
    int status = 0;
    bool reaped = false;
    for (int i = 0; i < 3000 && !reaped; ++i) {  // a hang guard of 30 s; the loop ends with the child
      fd_set fds;
      FD_ZERO(&fds);
      FD_SET(master, &fds);
      timeval wait{0, 10000};
      if (::select(master + 1, &fds, nullptr, nullptr, &wait) > 0) {
        char buffer[4096];
        const ssize_t n = ::read(master, buffer, sizeof buffer);
        if (n > 0)
          seen.append(buffer, std::size_t(n));
        else
          ::usleep(10000);  // no slave open (EIO at once): the guard's pace, not a spin
      }
      reaped = ::waitpid(child, &status, WNOHANG) == child;
    }
    if (!reaped) {  // hung: not left running past the test (review)
      ::kill(child, SIGKILL);
      ::waitpid(child, &status, 0);
    }
    termios after{};
    ASSERT_EQ(tcgetattr(master, &after), 0);  // the terminal's own settings, as the shell gets them back
    ::close(master);
    ASSERT_TRUE(WIFEXITED(status)) << "mode " << mode << ": " << seen;
    EXPECT_EQ(WEXITSTATUS(status), 1) << seen;
    const std::string said = stdio_on_it ? seen : read_text(output);
    EXPECT_NE(said.find(port + ": the terminal aumer runs in, not a serial port"), std::string::npos)
        << "mode " << mode << ": " << said;
    EXPECT_EQ(seen.find("<S"), std::string::npos)
        << "frames for the board on the operator's terminal: " << seen;
    EXPECT_TRUE(after.c_lflag & ECHO) << "left without echo; " << port;
    EXPECT_TRUE(after.c_lflag & ICANON) << "left without line editing; " << port;
  }
}

// Tryout: a port that is not the motor board (it never answers) gave "ok": true, exit 0 and no message; a
// FIFO as the camera's recording hung the console for good. Each is one error naming it, and "ok": false.
TEST_F(Cli, HeadlessConsoleWithABoardThatNeverAnswersOrAFifoCameraSaysSo) {
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(grantpt(master), 0);
  ASSERT_EQ(unlockpt(master), 0);
  const std::string port = ptsname(master);  // held open, never written
  fs::create_directories(dir_ / "frames");
  cv::imwrite((dir_ / "frames" / "0.png").string(),
              aumer::sim::render_ceiling({}, {}, aumer::sim::CeilingScene::corridor(),
                                         aumer::sim::SensorEffects::clean()));
  const fs::path config = dir_ / "silent_board.yaml";
  std::ofstream(config) << "camera: {source: \"file:" << (dir_ / "frames").string() << "\"}\n"
                        << "motor_board: {port: " << port << "}\n";
  const CommandResult r = run("console --headless --duration 2 --config " + config.string());
  close(master);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("motor board: no answer on " + port), std::string::npos) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary.at("ok"), false) << r.out;
  EXPECT_EQ(summary.at("error"),
            "the motor board never answered (motor_board.port in " + config.string() + ")");
  EXPECT_EQ(summary.at("board_answered"), false);
  EXPECT_EQ(summary.at("link_losses"), 0) << "a board that never answered lost no link";
  const fs::path fifo = dir_ / "fifo.avi";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::ofstream(config) << "camera: {source: \"file:" << fifo.string() << "\"}\n";
  const CommandResult hung = run("console --headless --duration 2 --config " + config.string());
  EXPECT_EQ(hung.exit_code, 1) << hung.err;
  EXPECT_NE(hung.err.find("fifo.avi: is not a regular file"), std::string::npos) << hung.err;
  // A file name is any bytes: one that is not UTF-8 in the summary line is replaced, not an "internal error"
  // with nothing on stdout (review: nlohmann's dump() threw on it).
  const fs::path odd = dir_ / "bad\xff.yaml";
  std::ofstream(odd) << "camera: {source: \"file:/nonexistent/x.avi\"}\n";
  const CommandResult named = run("console --headless --duration 1 --config '" + odd.string() + "'");
  EXPECT_EQ(named.exit_code, 1) << named.err;
  const auto odd_summary = nlohmann::json::parse(named.out, nullptr, false);
  ASSERT_TRUE(odd_summary.is_object()) << named.out;
  EXPECT_EQ(odd_summary.at("ok"), false);
  EXPECT_NE(odd_summary.at("error").get<std::string>().find("bad\uFFFD.yaml"), std::string::npos)
      << named.out;
}

// Operator tryout: an integrator who set motor_board.port and not camera.source still had the rendered
// camera, and the console ended (exit 1) saying only that it "needs motor_board.port: sim". It is a config
// error (exit 2), naming the file, the two keys and what to set.
TEST_F(Cli, ARealBoardWithTheRenderedCameraIsAConfigErrorSayingWhatToSet) {
  const fs::path config = dir_ / "real_board.yaml";
  std::ofstream(config) << "motor_board: {port: /dev/ttyUSB7}\n";
  for (const char* mode : {"--headless --duration 1", ""}) {
    const CommandResult r = run(std::string("console ") + mode + " --config " + config.string());
    EXPECT_EQ(r.exit_code, 2) << mode << r.err;
    EXPECT_NE(r.err.find(config.string() + ": camera.source is sim"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("motor_board.port is /dev/ttyUSB7"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("set camera.source to the robot's camera"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
  }
}

TEST_F(Cli, HeadlessConsoleQuitsCleanlyOnSigterm) {
  const fs::path log = dir_ / "term";
  const std::string command = std::string(AUMER_BINARY) + " console --headless --auto --log " + log.string() +
                              " >" + (dir_ / "out.json").string() + " 2>" + (dir_ / "err.txt").string() +
                              " & pid=$!; " + wait_for_auto_rows(log / "session.csv", 60) +
                              "kill -TERM $pid; wait $pid";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << read_text(dir_ / "err.txt");
  const auto summary = nlohmann::json::parse(read_text(dir_ / "out.json"));
  EXPECT_EQ(summary["mode"], "auto") << "the mode it ran in, not the shutdown's";
  EXPECT_TRUE(summary["ran_auto"].get<bool>());
  EXPECT_EQ(summary["final_cmd_v_mps"].get<double>(), 0.0) << "the engine stopped the robot on the way out";
  const auto rows = read_csv(log / "session.csv");
  EXPECT_GT(rows.size(), 60u);
  int auto_rows = 0;
  for (const auto& row : rows)
    auto_rows += row.at("mode") == "auto";
  EXPECT_GT(auto_rows, 50) << "--auto started autonomous driving once the pose was known\n"
                           << read_text(dir_ / "err.txt");
}

TEST_F(Cli, ConsoleWindowUnderXvfbDrivesWithTheUpArrowAndShowsEveryArea) {
  // A real window on a virtual display, looked at through x11vnc, keys pressed with xdotool.
  const fs::path out = dir_ / "window";
  const std::string command = "AUMER=" + std::string(AUMER_BINARY) +
                              " " AUMER_SOURCE_DIR "/tools/console-under-xvfb " + out.string() + " >" +
                              (dir_ / "xvfb.txt").string() + " 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << read_text(dir_ / "xvfb.txt");
  int forward = 0;
  for (const auto& row : read_csv(out / "session.csv"))
    forward += row.at("mode") == "manual" && std::stod(row.at("cmd_v_mps")) > 0.15;
  EXPECT_GT(forward, 50) << "the Up arrow produced a forward speed command";
  for (const char* name : {"console.png", "idle.png", "vnc.png"}) {
    const cv::Mat shot = cv::imread((out / name).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(shot.empty()) << name;
    EXPECT_EQ(shot.cols, 1280);
    // Every area is drawn: the video (bright ceiling) top left, dark panels elsewhere, text everywhere.
    cv::Scalar mean, stddev;
    cv::meanStdDev(shot(cv::Rect(20, 40, 600, 440)), mean, stddev);
    EXPECT_GT(mean[0], 90) << name << ": the camera image";
    for (const cv::Rect area : {cv::Rect(660, 40, 600, 360), cv::Rect(660, 430, 600, 330),
                                cv::Rect(0, 775, 1280, 25), cv::Rect(10, 545, 620, 200)}) {
      cv::meanStdDev(shot(area), mean, stddev);
      EXPECT_GT(stddev[0], 8) << name << ": an empty area at " << area;
    }
  }
}

// The console in a real window under Xvfb, one operator scenario of tools/console-under-xvfb (xdotool keys
// and mouse, X's default auto-repeat); the assertions read the session log it wrote: its rows, and the
// engine's events in the MCAP file.
struct WindowRun {
  std::vector<std::map<std::string, std::string>> rows;
  std::vector<std::pair<double, std::string>> events;  // (t_s, text) from /aumer/events
  std::string output;
  // The time of the first event containing `text` at or after `after_s`; NaN when there is none.
  double event_at(const std::string& text, double after_s = -1) const {
    for (const auto& [t, e] : events)
      if (t >= after_s && e.find(text) != std::string::npos) return t;
    return NAN;
  }
  // The rows logged more than 0.1 s after `stopped_s`, each checked to command no speed (a failure names
  // its time); how many there were.
  int rows_stopped_after(double stopped_s) const {
    int after = 0;
    for (const auto& row : rows)
      if (std::stod(row.at("t_s")) > stopped_s + 0.1) {
        ++after;
        EXPECT_EQ(std::stod(row.at("cmd_v_mps")), 0.0) << "driving at " << row.at("t_s") << " s";
      }
    return after;
  }
  // Rows as runs of the sign of the speed command (+1 above 0.1 m/s, −1 below −0.1 m/s, 0 at zero): one
  // (sign, first t_s, last t_s) per run; rows in between (ramping) are skipped.
  std::vector<std::tuple<int, double, double>> speed_runs() const {
    std::vector<std::tuple<int, double, double>> runs;
    for (const auto& row : rows) {
      const double v = std::stod(row.at("cmd_v_mps")), t = std::stod(row.at("t_s"));
      const int sign = v > 0.1 ? 1 : v < -0.1 ? -1 : v == 0.0 ? 0 : 2;
      if (sign == 2) continue;
      if (runs.empty() || std::get<0>(runs.back()) != sign)
        runs.emplace_back(sign, t, t);
      else
        std::get<2>(runs.back()) = t;
    }
    return runs;
  }
};

class ConsoleWindow : public Cli {
 protected:
  WindowRun run_window(const std::string& scenario, const std::string& size = "1280x800") {
    const fs::path out = dir_ / scenario;
    const std::string command =
        "AUMER=" + std::string(AUMER_BINARY) + " " AUMER_SOURCE_DIR "/tools/console-under-xvfb " +
        out.string() + " " + size + " " + scenario + " >" + (dir_ / (scenario + ".txt")).string() + " 2>&1";
    const int status = std::system(command.c_str());
    WindowRun run;
    run.output = read_text(dir_ / (scenario + ".txt"));
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << run.output;
    if (!fs::exists(out / "session.csv")) return run;
    run.rows = read_csv(out / "session.csv");
    for (const std::string& payload : aumer::test::read_mcap(read_text(out / "session.mcap")).payloads) {
      const auto message = nlohmann::json::parse(payload, nullptr, false);
      if (message.is_object() && message.contains("text") && message.contains("t_s"))
        run.events.emplace_back(message["t_s"].get<double>(), message["text"].get<std::string>());
    }
    return run;
  }
};

TEST_F(ConsoleWindow, EscStopsAutonomousDrivingWhileATextFieldHasTheKeyboard) {
  const WindowRun run = run_window("text-stop");
  const double started = run.event_at("autonomous: started");
  ASSERT_TRUE(std::isfinite(started)) << run.output;
  // Typed into the spinner and applied with Enter: the field takes the typing. Then typed again, and Esc
  // while the field had the keyboard: it stops, and the half-typed value is never applied.
  const double typed = run.event_at("lateral target 0.050 m", started);
  ASSERT_TRUE(std::isfinite(typed)) << "the text field never took the typing";
  const double stopped = run.event_at("autonomous: stopped: stopped by the operator", typed);
  ASSERT_TRUE(std::isfinite(stopped)) << "the first Esc only ended the edit";
  EXPECT_FALSE(std::isfinite(run.event_at("lateral target 0.3", typed))) << "a value applied before Enter";
  EXPECT_FALSE(std::isfinite(run.event_at("lateral target 0.000", typed)))
      << "Esc applied the reverted value";
  EXPECT_FALSE(std::isfinite(run.event_at("lateral target 0.4", typed)))
      << "Space left the typed value in the field, and Enter applied it";
  int driving = 0, after = 0;
  for (const auto& row : run.rows) {
    const double t = std::stod(row.at("t_s")), v = std::stod(row.at("cmd_v_mps"));
    driving += t < typed && row.at("mode") == "auto" && v > 0.1;
    if (t > stopped + 0.1) {
      ++after;
      EXPECT_EQ(v, 0.0) << "still driving at " << t << " s";
    }
  }
  EXPECT_GT(driving, 10) << "it was driving autonomously before";
  EXPECT_GT(after, 5);
}

// A gain typed as xdotool types it, right after the pointer jumps onto the field: every value applied whole
// (it lost its first digit in 4 of 15 tries: ImGui 1.86 took the 4 in the frame that made Ctrl+A's
// selection, and the 1 replaced both).
TEST_F(ConsoleWindow, AGainTypedRightAfterAClickAndCtrlAAppliesWhole) {
  const WindowRun run = run_window("gain-typing");
  std::vector<std::string> applied;
  for (const auto& [t, text] : run.events)
    if (const auto at = text.find("controller gains: Kc "); at != std::string::npos)
      applied.push_back(text.substr(at + 21, text.find(',', at) - at - 21));
  const std::vector<std::string> typed = {"41", "42", "43", "44", "45", "46"};
  EXPECT_EQ(applied, typed) << run.output;
}

// Review: ImGui sees a click only once the input queued before it has been handed over, a frame a character
// of typed text, so the window stops on the press itself (its hit test of the STOP button, as Esc is a
// key callback's). Here that press, behind a burst of 40 characters, stops, and nothing typed is applied;
// the pointer then moved onto Start does not restart it.
TEST_F(ConsoleWindow, AClickOnStopBehindABurstOfTypingStops) {
  const WindowRun run = run_window("stop-click");
  const double started = run.event_at("autonomous: started");
  ASSERT_TRUE(std::isfinite(started)) << run.output;
  const double stopped = run.event_at("autonomous: stopped: stopped by the operator", started);
  ASSERT_TRUE(std::isfinite(stopped)) << "the click on STOP did not stop";
  EXPECT_GT(run.rows_stopped_after(stopped), 5);
  EXPECT_FALSE(std::isfinite(run.event_at("lateral target 0.000", started))) << "nothing typed was applied";
  EXPECT_FALSE(std::isfinite(run.event_at("autonomous: started", stopped)))
      << "the click, handed to ImGui late, was taken where the pointer was by then: on Start (review)";
}

TEST_F(ConsoleWindow, StartIsRefusedWithTheMotorsOffAndEnablingThemNeverMoves) {
  const WindowRun run = run_window("motors-off");
  const double disabled = run.event_at("motors: disabled");
  ASSERT_TRUE(std::isfinite(disabled)) << run.output;
  const double refused = run.event_at("autonomous: Start refused", disabled);
  ASSERT_TRUE(std::isfinite(refused)) << "F5 with the motors off must be refused, and say so";
  for (const auto& [t, text] : run.events) {
    if (t >= refused && text.find("Start refused") != std::string::npos) {
      EXPECT_NE(text.find("motor"), std::string::npos) << "the reason names the motors: " << text;
    }
  }
  const double enabled = run.event_at("motors: enabled", refused);
  ASSERT_TRUE(std::isfinite(enabled));
  EXPECT_FALSE(std::isfinite(run.event_at("autonomous: started"))) << "nothing started autonomous driving";
  double y_lo = 1e9, y_hi = -1e9;
  int after_enable = 0;
  for (const auto& row : run.rows) {
    EXPECT_EQ(std::stod(row.at("cmd_v_mps")), 0.0) << row.at("t_s");
    EXPECT_EQ(std::stod(row.at("cmd_omega_radps")), 0.0) << row.at("t_s");
    EXPECT_EQ(row.at("mode"), "manual") << row.at("t_s");
    if (std::stod(row.at("t_s")) > enabled) ++after_enable;
    if (row.at("vision_ok") == "1") {
      y_lo = std::min(y_lo, std::stod(row.at("y_m")));
      y_hi = std::max(y_hi, std::stod(row.at("y_m")));
    }
  }
  EXPECT_GT(after_enable, 100) << "a second or more with the motors enabled again";
  EXPECT_LT(y_hi - y_lo, 0.005) << "the robot moved";
}

TEST_F(ConsoleWindow, AHeldArrowTakesOverFromAutonomousDrivingAtOnce) {
  const WindowRun run = run_window("takeover");
  const double started = run.event_at("autonomous: started");
  ASSERT_TRUE(std::isfinite(started)) << run.output;
  const double took_over = run.event_at("autonomous: stopped: manual driving took over", started);
  ASSERT_TRUE(std::isfinite(took_over)) << "the arrow did nothing while autonomous driving ran";
  int manual_forward = 0;
  for (const auto& row : run.rows)
    manual_forward += std::stod(row.at("t_s")) >= took_over && row.at("mode") == "manual" &&
                      std::stod(row.at("cmd_v_mps")) > 0.15;
  EXPECT_GT(manual_forward, 50) << "the operator drove, with no Stop pressed first";
  EXPECT_EQ(std::stod(run.rows.back().at("cmd_v_mps")), 0.0) << "and the release stopped it";
}

TEST_F(ConsoleWindow, AnArrowHeldWithXsDefaultAutoRepeatNeverDipsToZero) {
  const WindowRun run = run_window("held-key");
  ASSERT_FALSE(run.rows.empty()) << run.output;
  EXPECT_NE(read_text(dir_ / "held-key" / "xset.txt").find("660"), std::string::npos)
      << "X's default delay was in force";
  int forward_runs = 0;
  double longest_s = 0;
  for (const auto& [sign, first, last] : run.speed_runs())
    if (sign == 1) {
      ++forward_runs;
      longest_s = std::max(longest_s, last - first);
    }
  // One press held 2.5 s: one unbroken run of speed, well past the 0.5 s lease and X's 660 ms first repeat.
  EXPECT_EQ(forward_runs, 1) << "the speed dipped while the key was held";
  EXPECT_GT(longest_s, 1.2);
  EXPECT_EQ(std::get<0>(run.speed_runs().back()), 0) << "the release stopped it";
}

// Operator tryout: a speed typed into the slider (Ctrl+click) took effect keystroke by keystroke, and a Stop
// in the middle left the half-typed value in force. Typed, it applies when the field is left with Enter; a
// Stop discards it, as the spinners' edits.
TEST_F(ConsoleWindow, ASpeedTypedIntoTheSliderAppliesOnEnterAndAStopDiscardsIt) {
  const WindowRun run = run_window("slider-typing");
  ASSERT_FALSE(run.rows.empty()) << run.output;
  std::vector<double> held_speeds;  // the speed of each hold of HOLD TO DRIVE
  bool moving = false;
  for (const auto& row : run.rows) {
    const double v = std::stod(row.at("cmd_v_mps"));
    if (std::abs(v) > 0.01 && !moving) held_speeds.push_back(v);
    moving = std::abs(v) > 0.01;
  }
  ASSERT_EQ(held_speeds.size(), 2u) << run.output;
  EXPECT_NEAR(held_speeds[0], 0.2, 1e-6) << "the 0.05 typed before Space applied";
  EXPECT_NEAR(held_speeds[1], 0.1, 1e-6) << "the 0.1 typed and Enter did not apply";
}

// Operator tryout: a lateral target typed "0,2" was read as 2 m (ImGui's number fields drop the comma), a
// look-ahead "0,3" as 3 m: a decimal comma is the decimal point.
TEST_F(ConsoleWindow, ADecimalCommaIsTheDecimalPoint) {
  const WindowRun run = run_window("decimal-comma");
  EXPECT_TRUE(std::isfinite(run.event_at("tuning: lateral target 0.200 m"))) << run.output;
  EXPECT_FALSE(std::isfinite(run.event_at("lateral target 2 m refused"))) << run.output;
}

// Operator tryout: over x11vnc, which turns X's auto-repeat off while a viewer is connected, a held arrow
// drove 1.5 s and stopped without a word. In a real window with `xset r off`: it stops after a second without
// key events, and the notice names the auto-repeat.
TEST_F(ConsoleWindow, AnArrowHeldWithAutoRepeatOffStopsSayingWhy) {
  const WindowRun run = run_window("held-key-no-repeat");
  ASSERT_FALSE(run.rows.empty()) << run.output;
  EXPECT_NE(read_text(dir_ / "held-key-no-repeat" / "xset.txt").find("off"), std::string::npos)
      << "auto-repeat was not off";
  const double said_s = run.event_at("the X server's keyboard auto-repeat is off (x11vnc");
  ASSERT_TRUE(std::isfinite(said_s)) << run.output;
  // The key is let go only once the notice is in the log (flushed twice a second), so a drive that ends by
  // the notice ended on the lease, with the key still down; no bound on how long that took (a busy machine).
  int forward_runs = 0;
  for (const auto& [sign, first, last] : run.speed_runs())
    if (sign == 1) {
      ++forward_runs;
      EXPECT_GT(last - first, 0.5) << "it drove while the key was held";
      EXPECT_LE(last, said_s + 0.1) << "it drove on past the notice";
    }
  EXPECT_EQ(forward_runs, 1);
}

// Operator tryout: STOP held down (Space, or the button with the mouse), F5 started autonomous driving under
// it. In a real window: Start is refused while Stop is held, both ways, and nothing drives.
TEST_F(ConsoleWindow, StartIsRefusedWhileStopIsHeld) {
  const WindowRun run = run_window("stop-held");
  ASSERT_FALSE(run.rows.empty()) << run.output;
  int refusals = 0;
  for (const auto& [t, text] : run.events)
    refusals += text.find("Start refused: Stop is held") != std::string::npos;
  EXPECT_EQ(refusals, 2) << "one F5 under a held Space, one under the held STOP button";
  int stops = 0;
  for (const auto& [t, text] : run.events)
    stops += text == "stop: stopped by the operator";
  EXPECT_EQ(stops, 4) << "Space, the STOP button held (its press and ImGui's click on release are one Stop), "
                         "then a double click: two";
  EXPECT_FALSE(std::isfinite(run.event_at("autonomous: started")));
  for (const auto& row : run.rows) {
    EXPECT_EQ(row.at("mode"), "manual") << row.at("t_s");
    EXPECT_EQ(std::stod(row.at("cmd_v_mps")), 0.0) << row.at("t_s");
  }
}

// GIVEN the console driving by a held Up WHEN the X server goes away (a VNC or remote-desktop session ends)
// THEN it quits as for SIGTERM: the wheels braked to rest, the session log whole to its last row, the summary
// saying why, exit 1 (operator tryout: Xlib's exit(1) from inside the call that noticed, the log cut mid-row,
// and a segfault in the log thread).
TEST_F(ConsoleWindow, TheDisplayGoingAwayIsAQuitThatStopsTheRobot) {
  const WindowRun run = run_window("display-loss");
  ASSERT_FALSE(run.rows.empty()) << run.output;
  double driving_s = 0;
  for (const auto& row : run.rows)
    driving_s += std::stod(row.at("cmd_v_mps")) > 0.15 ? 0.01 : 0.0;
  EXPECT_GT(driving_s, 0.0) << "it drove before the display went";
  const auto& last = run.rows.back();
  EXPECT_EQ(std::stod(last.at("cmd_v_mps")), 0.0);
  EXPECT_LT(std::abs(std::stod(last.at("left_speed_radps"))), 0.02) << "the wheels at rest";
  EXPECT_LT(std::abs(std::stod(last.at("right_speed_radps"))), 0.02) << "the wheels at rest";
  EXPECT_TRUE(std::isfinite(run.event_at("shutting down: stopped, motors off"))) << run.output;
  const auto summary = nlohmann::json::parse(read_text(dir_ / "display-loss" / "console.json"));
  EXPECT_FALSE(summary["ok"].get<bool>());
  EXPECT_EQ(summary["error"], "the connection to the X display was lost; the console quit as for SIGTERM");
  EXPECT_EQ(summary["final_cmd_v_mps"].get<double>(), 0.0);
}

TEST_F(ConsoleWindow, LosingTheFocusStopsAHeldArrowAndSaysSo) {
  const WindowRun run = run_window("focus-loss");
  double first_drive = NAN;
  for (const auto& row : run.rows)
    if (std::isnan(first_drive) && std::stod(row.at("cmd_v_mps")) > 0.15)
      first_drive = std::stod(row.at("t_s"));
  ASSERT_TRUE(std::isfinite(first_drive)) << run.output;
  // (A window manager-less X server may report a focus change while the window maps: the loss that counts
  // is the one while Up drives.)
  const double lost = run.event_at("window lost focus", first_drive);
  ASSERT_TRUE(std::isfinite(lost)) << run.output;
  // Operator tryout: with Up still held as the focus came back, X's auto-repeat drove the robot from a press
  // the console never saw. Now the arrow drives only once released and pressed again in the window.
  double back = run.event_at("already held when the window got the focus", lost);
  EXPECT_TRUE(std::isfinite(back)) << "the notice names the arrow held as the focus came: " << run.output;
  if (!std::isfinite(back)) back = lost + 1.0;  // the script gives the focus back a second after the loss
  double drove_again = NAN;
  int driving = 0, after = 0;
  for (const auto& row : run.rows) {
    const double t = std::stod(row.at("t_s")), v = std::stod(row.at("cmd_v_mps"));
    driving += t < lost && v > 0.15;
    if (t > lost + 0.1 && std::isnan(drove_again)) {
      if (t > back && v > 0.15) {
        drove_again = t;
        continue;
      }
      ++after;
      EXPECT_EQ(v, 0.0) << "driving at " << t << " s with the focus elsewhere, or from the old press";
    }
  }
  EXPECT_GT(driving, 0) << "Up drove before the focus went";
  // (Rows are steps on the real clock here, fewer on a busy machine: the bounds are loose. The script holds
  // Up 1.5 s after giving the focus back, then releases it for 0.5 s.)
  EXPECT_GT(after, 50) << "a second with Up held in no window of ours, then 1.5 s in ours unpressed";
  EXPECT_GT(drove_again - back, 1.0) << "Up drove only after its release and a new press";
}

TEST_F(ConsoleWindow, WithNoCameraStartIsRefusedAndTheOperatorStillDrives) {
  const WindowRun run = run_window("camera-down");
  ASSERT_TRUE(std::isfinite(run.event_at("autonomous: Start refused"))) << run.output;
  EXPECT_FALSE(std::isfinite(run.event_at("autonomous: started")));
  int manual_forward = 0;
  for (const auto& row : run.rows) {
    EXPECT_EQ(row.at("vision_ok"), "0") << "no camera, no vision";
    manual_forward += row.at("mode") == "manual" && std::stod(row.at("cmd_v_mps")) > 0.15;
  }
  EXPECT_GT(manual_forward, 50) << "manual driving does not need the camera";
  EXPECT_EQ(std::stod(run.rows.back().at("cmd_v_mps")), 0.0);
  // A recording that never opened stays a camera fault to the end: the session is not "ok" (tryout: the file
  // camera's fault was cleared at the first step, and the summary said "ok": true).
  const auto summary = nlohmann::json::parse(read_text(dir_ / "camera-down" / "console.json"));
  EXPECT_EQ(summary.at("ok"), false) << run.output;
  EXPECT_NE(summary.at("error").get<std::string>().find("camera file:/nonexistent/aumer-camera/"),
            std::string::npos)
      << run.output;
}

// Operator tryout on an 800 × 600 screen: STOP clipped to "STOP (Esc" and narrower than Start. Here, as the
// window laid them out (AUMER_CONSOLE_LAYOUT), with a Start refused and the camera missing.
TEST_F(ConsoleWindow, OnAn800By600ScreenStopIsWholeAndNoNarrowerThanStart) {
  const WindowRun run = run_window("camera-down", "800x600");
  ASSERT_TRUE(std::isfinite(run.event_at("autonomous: Start refused"))) << run.output;
  const auto layout = nlohmann::json::parse(read_text(dir_ / "camera-down" / "layout.json"));
  const auto start = layout.at("start"), stop = layout.at("stop");
  const double stop_label_px = 17 * 7 + 2 * 4;  // "STOP (Esc, Space)" in ProggyClean, and its frame padding
  EXPECT_GE(stop[2].get<double>(), stop_label_px) << layout.dump();
  EXPECT_GE(stop[2].get<double>(), start[2].get<double>()) << layout.dump();
  EXPECT_LE(stop[0].get<double>() + stop[2].get<double>(), 800) << "inside the screen";
}

// Operator tryout on a 640 × 480 screen: the Controls panel scrolled STOP below its foot (Esc and Space still
// stopped, but the button was gone). The status bar has one then: clicked where the window drew it, it stops,
// once. The status bar also says the battery then (at 1280 × 600 the Power section was scrolled away), inside
// the screen (review: it ran past the edge).
TEST_F(ConsoleWindow, OnA640By480ScreenAStopButtonIsInViewAndStops) {
  const WindowRun run = run_window("small-screen", "640x480");
  const double started = run.event_at("autonomous: started");
  ASSERT_TRUE(std::isfinite(started)) << run.output;
  const auto layout = nlohmann::json::parse(read_text(dir_ / "small-screen" / "layout.json"));
  EXPECT_FALSE(layout.contains("stop")) << "the panel's STOP, scrolled away, is not clickable unseen\n"
                                        << layout.dump();
  // The notice too, with the panel's below its foot (review: a refusal could not be seen anywhere), inside.
  const auto notice = layout.at("status notice");
  EXPECT_LE(notice[0].get<double>() + notice[2].get<double>(), 640) << layout.dump();
  EXPECT_GT(notice[2].get<double>(), 100) << layout.dump();
  const auto stop = layout.at("status stop");
  EXPECT_GE(stop[1].get<double>(), 0) << layout.dump();
  EXPECT_LE(stop[1].get<double>() + stop[3].get<double>(), 480) << "inside the screen: " << layout.dump();
  EXPECT_LE(stop[0].get<double>() + stop[2].get<double>(), 640) << layout.dump();
  // Drawn there, red (a rectangle below the panel's foot, under the status bar's text, was clickable unseen).
  const cv::Mat shot = cv::imread((dir_ / "small-screen" / "small-screen.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(shot.empty());
  const cv::Rect button(int(stop[0].get<double>()), int(stop[1].get<double>()), int(stop[2].get<double>()),
                        int(stop[3].get<double>()));
  const cv::Scalar bgr = cv::mean(shot(button & cv::Rect(0, 0, shot.cols, shot.rows)));
  EXPECT_GT(bgr[2], 100) << "the STOP button's red, at " << button;
  EXPECT_GT(bgr[2], 2 * bgr[1]) << "the STOP button's red, at " << button;
  // AND the battery, its Power section scrolled away too, is said in the status bar, within the screen
  ASSERT_TRUE(layout.contains("status battery")) << layout.dump();
  const auto battery = layout.at("status battery");
  EXPECT_LE(battery[0].get<double>() + battery[2].get<double>(), 640) << layout.dump();
  const double stopped = run.event_at("autonomous: stopped: stopped by the operator", started);
  ASSERT_TRUE(std::isfinite(stopped)) << "the click on STOP did not stop";
  EXPECT_FALSE(std::isfinite(run.event_at("stop: stopped by the operator", stopped + 1e-6)))
      << "one click, one Stop (review: the release stopped again)";
  EXPECT_GT(run.rows_stopped_after(stopped), 3);
}

// Review: at 640 × 520 the Controls panel's foot cuts its STOP, and the status bar has one too; a press on
// the panel's part in view stopped only at the release (the window's hit test knew only the status bar's).
// Here the button is held down until the robot has stopped, then let go: the script waits for that stop.
TEST_F(ConsoleWindow, APressOnAStopCutByThePanelsFootStopsAtThePress) {
  const WindowRun run = run_window("partial-stop", "640x520");
  const double started = run.event_at("autonomous: started");
  ASSERT_TRUE(std::isfinite(started)) << run.output;
  const auto layout = nlohmann::json::parse(read_text(dir_ / "partial-stop" / "layout-at-press.json"));
  ASSERT_TRUE(layout.contains("stop") && layout.contains("status stop"))
      << "this size no longer cuts the panel's STOP: choose one that does\n"
      << layout.dump();
  EXPECT_TRUE(std::isfinite(run.event_at("autonomous: stopped: stopped by the operator", started)))
      << run.output;
}

// Review: three presses on STOP that a frame's delay misread. (1) The press, a wheel notch and the release
// together: the notch scrolled Start under the press before ImGui saw it, and the release started autonomous
// driving again (6 tries in 6). (2) The press, the pointer moved onto Start and the release together: the
// press was hit-tested where the pointer had gone (2 in 5). (3) A click on STOP behind a burst of typing:
// ImGui read the button live a frame early, then again when handed over, and stopped twice. Mouse tryout:
// (4) a notch and at once a press on the STOP as drawn: the notch was drawn first, so the press landed on
// Start (3 in 3); (5) a notch and a click together on text a notch above Start started autonomous driving
// (4 in 4). Review of those fixes: (6) as (5), the notch handed over behind typed text and the click 0.4 s
// after it, started (4 in 4: the 0.3 s rule was timed from the notch's callback); (7) behind typed text, a
// click on STOP and then one elsewhere restarted it (2 in 2: the second press reset the first's "was a
// Stop"); (8) a press where the status bar's STOP was drawn, 0.12 s after a notch took it away, did not stop
// (2 in 2). Each stops once now, and nothing starts but the script's own six F5s.
TEST_F(ConsoleWindow, PressesOnStopThatAFramesDelayMisreadStopOnceAndStartNothing) {
  const WindowRun run = run_window("stop-races", "640x520");
  int started = 0, stopped = 0, stops = 0;
  for (const auto& [t, text] : run.events) {
    started += text == "autonomous: started";
    stopped += text == "autonomous: stopped: stopped by the operator";
    stops += text == "stop: stopped by the operator";
  }
  EXPECT_EQ(started, 6) << run.output;
  EXPECT_EQ(stopped, 6) << run.output;
  EXPECT_EQ(stops, 0) << "a second Stop for one click\n" << run.output;
}

// Review: ImGui sees a click seconds late behind typed text, and a Stop in between did not win: Start clicked
// and then Esc, Space or STOP 0.3 s later stopped, and the Start's late click started autonomous driving
// again (3 in 3 with STOP); HOLD TO DRIVE pressed and then Esc drove after the Esc. A click on Start with the
// mouse starts (no window test had clicked it: every Start was F5).
TEST_F(ConsoleWindow, AStopAfterAPressOnStartOrHoldToDriveWinsOverItsLateClick) {
  const WindowRun run = run_window("late-clicks");
  const double started = run.event_at("autonomous: started");
  ASSERT_TRUE(std::isfinite(started)) << "a mouse click on Start did not start\n" << run.output;
  const double stopped = run.event_at("autonomous: stopped: stopped by the operator", started);
  ASSERT_TRUE(std::isfinite(stopped)) << run.output;
  const double hold_refused = run.event_at("HOLD TO DRIVE not taken: a Stop came after its press", stopped);
  ASSERT_TRUE(std::isfinite(hold_refused)) << run.output;
  EXPECT_TRUE(std::isfinite(run.event_at("Start not taken: a Stop came after its press", stopped)))
      << run.output;
  // Third review: ImGui read a late release where the pointer had gone, so a click on Start behind typing,
  // the pointer moved off after it, was lost, and a press slid off Start and let go there, the pointer
  // brought back, started. Only the last case's late click starts, and nothing drove before it.
  const double late_start = run.event_at("autonomous: started", stopped);
  ASSERT_TRUE(std::isfinite(late_start)) << "the late click on Start was lost\n" << run.output;
  // After the script's marker (F5 refused with Space held), which comes after the slid-off press.
  const double marker = run.event_at("autonomous: Start refused: Stop is held", hold_refused);
  ASSERT_TRUE(std::isfinite(marker)) << run.output;
  EXPECT_GT(late_start, marker) << "a Start's late click won over the Stop after it, or the slid-off press "
                                   "started\n"
                                << run.output;
  int between = 0;
  for (const auto& row : run.rows)
    if (const double t = std::stod(row.at("t_s")); t > stopped + 0.1 && t < late_start) {
      ++between;
      EXPECT_EQ(std::stod(row.at("cmd_v_mps")), 0.0) << "driving at " << t << " s, after the Stops";
    }
  EXPECT_GT(between, 100);
  EXPECT_FALSE(std::isfinite(run.event_at("autonomous: started", late_start + 1e-6))) << run.output;
}

TEST_F(ConsoleWindow, TheMouseAloneDrivesForwardAndInReverseOnlyWhileTheButtonIsHeld) {
  const WindowRun run = run_window("mouse");
  ASSERT_FALSE(run.rows.empty()) << run.output;
  std::vector<int> signs;
  for (const auto& [sign, first, last] : run.speed_runs())
    if (last - first > 0.2 || sign == 0) signs.push_back(sign);
  // At rest, forward while held, stopped on release, reverse after the slider, stopped again; then held with
  // the pointer still past 3 s: reverse, stopped under the held button, with the notice; then held, slid off
  // the button (stopped: operator tryout, it drove on with the button drawn released) and back onto it.
  EXPECT_EQ(signs, (std::vector<int>{0, 1, 0, -1, 0, -1, 0, -1, 0, -1, 0}));
  for (const auto& row : run.rows)
    EXPECT_EQ(row.at("mode"), "manual");
  const double notice_s = run.event_at("HOLD TO DRIVE stopped: held 3 s with the pointer still");
  ASSERT_TRUE(std::isfinite(notice_s)) << run.output;
  // The reverse run the notice came in: the last one begun before it, the third of the four reverse holds.
  std::tuple<int, double, double> still_hold{0, NAN, NAN};
  int reverse_runs_before = 0;
  for (const auto& r : run.speed_runs())
    if (std::get<0>(r) == -1 && std::get<1>(r) < notice_s && std::get<2>(r) - std::get<1>(r) > 0.2) {
      still_hold = r;
      ++reverse_runs_before;
    }
  EXPECT_EQ(reverse_runs_before, 2) << "only the hold held still was stopped";
  EXPECT_LE(std::get<2>(still_hold), notice_s + 0.1) << "the drive stopped with the notice";
}

}  // namespace

namespace {

TEST_F(Cli, SessionLogKilledAtARandomMomentKeepsEveryRowUpToTheLastFlush) {
  std::random_device entropy;
  const unsigned seed = entropy();
  std::mt19937 rng(seed);
  const int kill_after_ms = std::uniform_int_distribution<int>(0, 2500)(rng);
  const fs::path log = dir_ / "killed";
  // Killed a random time after the log holds 60 rows of autonomous driving (an event, not a wall-clock
  // guess of how fast a busy machine starts up); the rows flushed by then are counted first.
  const fs::path before = dir_ / "rows_before.txt";
  const std::string command = std::string(AUMER_BINARY) + " console --headless --auto --log " + log.string() +
                              " >/dev/null 2>&1 & pid=$!; " + wait_for_auto_rows(log / "session.csv", 60) +
                              "wc -l < " + (log / "session.csv").string() + " > " + before.string() +
                              "; sleep " + std::to_string(kill_after_ms / 1000.0) +
                              "; kill -KILL $pid; wait $pid";
  ASSERT_NE(std::system(command.c_str()), -1);
  SCOPED_TRACE("killed " + std::to_string(kill_after_ms) + " ms after 60 rows (seed " + std::to_string(seed) +
               ")");
  const int rows_before = std::stoi(read_text(before)) - 1;  // less the header
  // Every complete line is a whole row; only the very last may be cut.
  const std::string csv = read_text(log / "session.csv");
  std::stringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  const auto columns = std::count(line.begin(), line.end(), ',');
  double last_t = -1;
  int rows = 0;
  while (std::getline(lines, line)) {
    if (lines.eof() && csv.back() != '\n') break;  // the cut line
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), columns) << line;
    last_t = std::stod(line);
    ++rows;
  }
  // Nothing that was written before the kill is lost, and it kept writing after.
  EXPECT_GE(rows, rows_before) << "last row at " << last_t << " s";
  EXPECT_GT(rows, 50);
  const auto mcap = aumer::test::read_mcap(read_text(log / "session.mcap"));
  EXPECT_TRUE(mcap.magic_ok);
  EXPECT_EQ(mcap.bad_chunk_crcs, 0);
  EXPECT_GE(mcap.chunks, 1);
  EXPECT_GT(mcap.messages, rows - 150) << "the MCAP file is readable up to its last complete chunk";
}

TEST_F(Cli, SweepRunsAGridOfSimsOnBothCoresAndWritesItsTableAndHeatmaps) {
  // GIVEN 2 tensions × 2 look-aheads × 2 seeds of short runs, two jobs at once
  const fs::path out = dir_ / "sweep";
  const CommandResult r =
      run("sweep --config " + config_ +
          " --tension 1.2,1.8 --lookahead 0.8,1.2 --seeds 1,2 --distance 2 --jobs 2 --out " + out.string());
  // THEN every job ran the real aumer sim, two at a time, and the table holds one row per job
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("8/8 jobs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 running"), std::string::npos) << "both cores in use: " << r.err;
  const std::vector<nlohmann::json> rows = lines_of(r.out);
  ASSERT_EQ(rows.size(), 8u);
  EXPECT_EQ(lines_of(read_text(out / "sweep.jsonl")), rows);
  std::set<std::tuple<double, double, unsigned>> combinations;
  for (const auto& row : rows) {
    combinations.insert(
        {row["tension_m"].get<double>(), row["lookahead_m"].get<double>(), row["seed"].get<unsigned>()});
    EXPECT_TRUE(row["ok"].get<bool>()) << row.dump();
    // The row is the run's own summary, not a copy made up by the sweep
    const auto summary =
        nlohmann::json::parse(read_text(fs::path(row["out"].get<std::string>()) / "summary.json"));
    EXPECT_EQ(summary["seed"], row["seed"]);
    EXPECT_EQ(summary["tension_m"], row["tension_m"]);
    EXPECT_EQ(summary["lookahead_m"], row["lookahead_m"]);
    // …with the look-ahead that steered (the spline raises 0.8 to 1.135 m at tension 1.2), and the target
    EXPECT_EQ(summary["steering_lookahead_m"], row["steering_lookahead_m"]);
    EXPECT_GE(row["steering_lookahead_m"].get<double>(), row["lookahead_m"].get<double>()) << row.dump();
    EXPECT_EQ(row["lateral_target_m"], 0.0) << row.dump();
    EXPECT_EQ(summary["tracking_J_m2"], row["tracking_J_m2"]);
    EXPECT_EQ(row["aumer"], aumer::app::version()) << "each row names the build that ran it";
    EXPECT_NEAR(summary["distance_m"].get<double>(), 2.0, 0.05);
  }
  EXPECT_EQ(combinations.size(), 8u);
  std::stringstream csv(read_text(out / "sweep.csv"));
  std::vector<std::string> csv_lines;
  for (std::string line; std::getline(csv, line);)
    csv_lines.push_back(line);
  ASSERT_EQ(csv_lines.size(), 9u);
  EXPECT_EQ(csv_lines[0].rfind("job,tension_m,lookahead_m,", 0), 0u) << csv_lines[0];
  for (const char* metric :
       {"tracking_J_m2", "J_ekf_m2", "max_abs_heading_deg", "heading_rms_after_3m_deg"}) {
    const cv::Mat heatmap = cv::imread((out / (std::string("heatmap_") + metric + ".png")).string());
    ASSERT_FALSE(heatmap.empty()) << metric;
    EXPECT_GE(heatmap.cols, 2 * 110);  // one column per tension, one row per look-ahead
    EXPECT_GE(heatmap.rows, 2 * 60);
  }
}

TEST_F(Cli, SweepPrintsItsJobsAsCommandLinesThatRunElsewhereAndCollects) {
  // GIVEN the job list of a 2 × 2 sweep
  const fs::path out = dir_ / "sweep";
  const std::string grid =
      "sweep --config " + config_ + " --lookahead 0.8,1.2 --seeds 3,4 --distance 1 --out " + out.string();
  const CommandResult listed = run(grid + " --print-jobs");
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  std::stringstream lines(listed.out);
  std::vector<std::string> jobs;
  for (std::string line; std::getline(lines, line);)
    jobs.push_back(line);
  ASSERT_EQ(jobs.size(), 4u);
  EXPECT_FALSE(fs::exists(out)) << "--print-jobs runs nothing";
  // WHEN a scheduler runs each line as it stands (a shell, as GNU parallel does)
  for (const std::string& job : jobs) {
    EXPECT_NE(job.find(" sim --config "), std::string::npos) << job;
    ASSERT_EQ(std::system((job + " >/dev/null 2>&1").c_str()), 0) << job;
  }
  // THEN --collect builds the table from their output directories
  const CommandResult collected = run(grid + " --collect");
  ASSERT_EQ(collected.exit_code, 0) << collected.err;
  const std::vector<nlohmann::json> rows = lines_of(collected.out);
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& row : rows) {
    EXPECT_TRUE(row["ok"].get<bool>()) << row.dump();
    EXPECT_TRUE(row["exit_code"].is_null()) << "run elsewhere: its exit code is not known here";
  }
  EXPECT_TRUE(fs::exists(out / "heatmap_tracking_J_m2.png"));
  // AND a run that is missing gives a row that says so, never a result
  fs::remove_all(rows[1]["out"].get<std::string>());
  const CommandResult partial = run(grid + " --collect");
  EXPECT_EQ(partial.exit_code, 1);
  const auto partial_rows = lines_of(partial.out);
  ASSERT_EQ(partial_rows.size(), 4u);
  EXPECT_FALSE(partial_rows[1]["ok"].get<bool>());
  EXPECT_TRUE(partial_rows[1]["tracking_J_m2"].is_null());
  // AND a directory holding another grid's run is not taken for this one's
  const CommandResult other =
      run("sweep --config " + config_ + " --lookahead 0.9,1.2 --seeds 3,4 --distance 1 --out " +
          out.string() + " --collect");
  EXPECT_EQ(other.exit_code, 1);
  const auto other_rows = lines_of(other.out);
  ASSERT_EQ(other_rows.size(), 4u);
  EXPECT_FALSE(other_rows[0]["ok"].get<bool>()) << other_rows[0].dump();
  EXPECT_NE(other_rows[0]["failure"].get<std::string>().find("another run"), std::string::npos);
  EXPECT_TRUE(other_rows[2]["ok"].get<bool>()) << "lookahead 1.2 is in both grids";
  // AND neither is a grid of another distance or speed (their 1 m runs were collected as 13.2 m ones); with
  // none of its own runs in the folder, nothing is collected and the table there is left as it was (a CLI
  // audit: it was replaced by failed rows, the heatmaps removed)
  const std::string table_before = read_text(out / "sweep.jsonl");
  for (const auto& [differs, key] :
       {std::pair<std::string, std::string>{"--distance 2", "requested_distance_m"},
        {"--distance 1 --speed 0.2", "speed_mps"},
        {"", "requested_distance_m"}}) {
    const CommandResult longer = run("sweep --config " + config_ + " --lookahead 0.8,1.2 --seeds 3,4 " +
                                     differs + " --out " + out.string() + " --collect");
    EXPECT_EQ(longer.exit_code, 2) << differs;
    EXPECT_TRUE(longer.out.empty()) << longer.out;
    EXPECT_NE(longer.err.find("holds this grid's run ("), std::string::npos) << longer.err;
    EXPECT_NE(longer.err.find("another run's (" + key + " differs"), std::string::npos) << longer.err;
    EXPECT_EQ(read_text(out / "sweep.jsonl"), table_before) << differs;
    EXPECT_TRUE(fs::exists(out / "heatmap_tracking_J_m2.png")) << differs;
  }
}

// Researcher tryout: runs made with lateral_target_m 0 were collected as a grid of a config whose target is
// 0.2 m (tracking J 0.0079 where its own run gives 0.19): summary.json records the target, the check did not
// read it. Nor anything else a job takes from the config rather than an axis.
TEST_F(Cli, SweepCollectTakesNoRunMadeWithAnotherConfigsSettings) {
  const fs::path out = dir_ / "sweep";
  const std::string grid = " --tension 1.524,2.286 --distance 0.5 --out " + out.string();
  ASSERT_EQ(run("sweep --config " + config_ + grid).exit_code, 0);
  // GIVEN the grid's own config, the runs are its own
  const CommandResult own = run("sweep --config " + config_ + grid + " --collect");
  ASSERT_EQ(own.exit_code, 0) << own.err;
  for (const auto& row : lines_of(own.out)) {
    EXPECT_TRUE(row["ok"].get<bool>()) << row.dump();
    EXPECT_EQ(row["lateral_target_m"], 0.0);
  }
  const std::string table_before = read_text(out / "sweep.jsonl");
  // WHEN the same grid is collected with configs that differ in what they set for every job
  for (const auto& [yaml, key] :
       {std::pair<std::string, std::string>{"control: {lateral_target_m: 0.2}\n", "lateral_target_m"},
        {"motor_board: {gains: thesis}\n", "gains"},
        {"estimator: {method: thesis}\n", "estimator"},
        {"camera: {source: 'sim:clean'}\n", "camera"},
        {"control: {controller: pure-pursuit}\n", "controller"}}) {
    const fs::path other = dir_ / "other.yaml";
    std::ofstream(other) << yaml;
    const CommandResult r = run("sweep --config " + other.string() + grid + " --collect");
    // THEN none of the runs is taken for its own: nothing is written, naming the setting
    EXPECT_EQ(r.exit_code, 2) << yaml << r.out;
    EXPECT_NE(r.err.find("another run's (" + key + " differs from the job's)"), std::string::npos)
        << yaml << r.err;
    EXPECT_EQ(read_text(out / "sweep.jsonl"), table_before) << yaml;
  }
  // AND the thesis preset's runs (its gains, estimator and runner-pair check) are its own when collected
  const fs::path thesis = dir_ / "thesis";
  const std::string thesis_grid =
      " --preset thesis --tension 1.524,2.286 --distance 0.5 --out " + thesis.string();
  ASSERT_EQ(run("sweep --config " + config_ + thesis_grid).exit_code, 0);
  const CommandResult thesis_own = run("sweep --config " + config_ + thesis_grid + " --collect");
  EXPECT_EQ(thesis_own.exit_code, 0) << thesis_own.out << thesis_own.err;
}

// Researcher tryout: a sweep of 2 m runs drew "0/1 ok" in every cell of heatmap_heading_rms_after_3m_deg.png
// while sweep.csv had ok = 1 (the settled RMS is null under 4 m): the cell counted the ok runs with data.
TEST(SweepHeatmap, ACellCountsItsOkRunsAndSaysHowManyHaveTheMetric) {
  using Lines = std::vector<std::string>;
  EXPECT_EQ(aumer::app::heatmap_cell_counts(1, 1, 0), (Lines{"1/1 ok", "no data"}));
  EXPECT_EQ(aumer::app::heatmap_cell_counts(2, 2, 2), (Lines{"2/2 ok"}));
  EXPECT_EQ(aumer::app::heatmap_cell_counts(3, 2, 1), (Lines{"2/3 ok", "1 with data"}));
  EXPECT_EQ(aumer::app::heatmap_cell_counts(2, 0, 0), (Lines{"0/2 ok"}));
}

TEST_F(Cli, SweepTakesEveryStartHeadingsRunAsItsOwn) {
  // A start heading reported through radians came back a bit off (15 → 14.999999999999998), and the sweep's
  // exact check then took the job's own run for another's; −180 is reported as 180.
  const CommandResult result =
      run("sweep --config " + config_ + " --start-heading 0,15,-180 --distance 0.3 --out " +
          (dir_ / "sw").string());
  const std::vector<nlohmann::json> rows = lines_of(result.out);
  ASSERT_EQ(rows.size(), 3u) << result.err;
  for (const auto& row : rows)
    EXPECT_EQ(row["failure"].get<std::string>().find("another run's"), std::string::npos) << row.dump();
  EXPECT_TRUE(rows[0]["ok"].get<bool>()) << rows[0].dump();
  EXPECT_TRUE(rows[1]["ok"].get<bool>()) << rows[1].dump();
}

TEST_F(Cli, SweepRunsThePresetOnEveryJobAndPassesOnlyWhatIsNamed) {
  // GIVEN a sweep of the thesis experiment over two tensions
  const fs::path out = dir_ / "thesis_sweep";
  const CommandResult r = run("sweep --config " + config_ + " --preset thesis --tension 1.524,1.905 " +
                              "--distance 1 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // THEN every job ran the preset: the thesis' estimator and controller in its lab
  const std::vector<nlohmann::json> rows = lines_of(r.out);
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& row : rows) {
    const auto summary =
        nlohmann::json::parse(read_text(fs::path(row["out"].get<std::string>()) / "summary.json"));
    EXPECT_EQ(summary["preset"], "thesis");
    EXPECT_EQ(summary["estimator"], "thesis");
    EXPECT_EQ(summary["controller"], "thesis-spline");
    EXPECT_EQ(summary["camera"], "lab");
    EXPECT_EQ(summary["feedback"], "vision");
    // …and the table says so
    EXPECT_EQ(row["preset"], "thesis");
    EXPECT_EQ(row["estimator"], "thesis");
    EXPECT_EQ(row["camera"], "lab");
  }
  // AND an option named on the sweep's command line still overrides the preset, in every job
  const CommandResult listed =
      run("sweep --config " + config_ + " --preset thesis --camera clean --tension " + "1.524,1.905 --out " +
          (dir_ / "x").string() + " --print-jobs");
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  std::stringstream lines(listed.out);
  int jobs = 0;
  for (std::string line; std::getline(lines, line); ++jobs) {
    EXPECT_NE(line.find("--preset thesis"), std::string::npos) << line;
    EXPECT_NE(line.find("--camera clean"), std::string::npos) << line;
    EXPECT_EQ(line.find("--controller"), std::string::npos) << line;
    EXPECT_EQ(line.find("--feedback"), std::string::npos) << line;
  }
  EXPECT_EQ(jobs, 2);
}

// Researcher tryout: an interrupt lost the whole table, said nothing and left the children running. The
// table holds what finished, the rest marked; the exit code is 130.
TEST_F(Cli, AnInterruptedSweepWritesItsPartialTableAndStopsItsJobs) {
  const fs::path out = dir_ / "stopped";
  const std::string sweep =
      std::string(AUMER_BINARY) + " sweep --config " + config_ + " --out " + out.string() +
      " --tension 1.2,1.5 --lookahead 1,2 --distance 5 --camera-rate 30 --latency 0.033 "
      "--jobs 1";
  // GIVEN the same grid run to its end before (review: the rows of jobs that did not run showed its results)
  ASSERT_EQ(std::system((sweep + " >/dev/null 2>&1").c_str()), 0);
  fs::remove(out / "runs" / "00001" / "stderr.txt");  // the file the interrupt below waits for
  // The interrupt once the second job has started, the first done (one job at a time); a hang guard of
  // 120 s, not a timing assertion.
  const std::string command = sweep + " >" + (dir_ / "out.jsonl").string() + " 2>" +
                              (dir_ / "err.txt").string() + " & pid=$!; for i in $(seq 2400); do [ -f " +
                              (out / "runs" / "00001" / "stderr.txt").string() +
                              " ] && break; sleep 0.05; done; kill -INT $pid; wait $pid";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130) << read_text(dir_ / "err.txt");
  EXPECT_NE(read_text(dir_ / "err.txt").find("interrupted: 1 of 4 jobs finished"), std::string::npos)
      << read_text(dir_ / "err.txt");
  const std::vector<nlohmann::json> rows = lines_of(read_text(out / "sweep.jsonl"));
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_TRUE(rows[0]["ok"].get<bool>()) << rows[0];
  EXPECT_EQ(rows[0]["exit_code"], 0);
  EXPECT_FALSE(rows[1]["ok"].get<bool>());
  EXPECT_EQ(rows[1]["failure"], "interrupted: the sweep was stopped during the run") << rows[1];
  for (std::size_t i = 2; i < 4; ++i) {
    EXPECT_EQ(rows[i]["failure"], "not run: the sweep was stopped before it") << rows[i];
    EXPECT_TRUE(rows[i]["exit_code"].is_null()) << "unknown, not 0";
    EXPECT_TRUE(rows[i]["tracking_J_m2"].is_null()) << "not the earlier sweep's result";
  }
  EXPECT_EQ(read_csv(out / "sweep.csv").size(), 4u);
  EXPECT_FALSE(fs::exists(out / "runs" / "00001" / "summary.json")) << "the running job was stopped";
  EXPECT_FALSE(fs::exists(out / "runs" / "00002")) << "and no job started after the interrupt";
}

// Researcher tryout: a second, smaller sweep into the same folder left the first one's heatmaps and runs
// beside its own table; two sweeps at once overwrote each other; --collect on nothing wrote failed rows.
TEST_F(Cli, ASweepReplacesAnEarlierOnesFilesAndHoldsItsFolderAlone) {
  const fs::path out = dir_ / "again";
  const std::string base = "sweep --config " + config_ + " --out " + out.string() + " --distance 0.3";
  ASSERT_EQ(run(base + " --tension 1.2,1.5 --lookahead 1,2").exit_code, 0);
  ASSERT_TRUE(fs::exists(out / "heatmap_tracking_J_m2.png"));
  ASSERT_TRUE(fs::exists(out / "runs" / "00003"));
  // The user's own files beside the sweep's are left alone (review: they were deleted)
  std::ofstream(out / "heatmap_my_figure.png") << "mine";
  std::ofstream(out / "runs" / "00002" / "notes.txt") << "mine";
  const CommandResult second = run(base + " --seeds 1,2");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_FALSE(fs::exists(out / "heatmap_tracking_J_m2.png")) << "no parameter swept: no heatmap";
  EXPECT_FALSE(fs::exists(out / "runs" / "00002" / "summary.json"));
  EXPECT_FALSE(fs::exists(out / "runs" / "00003"));
  EXPECT_TRUE(fs::exists(out / "heatmap_my_figure.png"));
  EXPECT_TRUE(fs::exists(out / "runs" / "00002" / "notes.txt"));
  EXPECT_EQ(read_csv(out / "sweep.csv").size(), 2u);
  // A sweep holding the folder keeps another out of it
  const int lock = ::open((out / ".sweep.lock").c_str(), O_RDWR);
  ASSERT_GE(lock, 0);
  ASSERT_EQ(::flock(lock, LOCK_EX | LOCK_NB), 0);
  const CommandResult blocked = run(base + " --seeds 3");
  EXPECT_EQ(blocked.exit_code, 2);
  EXPECT_NE(blocked.err.find("another sweep is writing to"), std::string::npos) << blocked.err;
  ::close(lock);
  // --collect on a folder without the grid's runs is an error, and it excludes --print-jobs
  const CommandResult nothing =
      run("sweep --config " + config_ + " --out " + (dir_ / "empty").string() + " --seeds 1,2 --collect");
  EXPECT_EQ(nothing.exit_code, 2);
  EXPECT_NE(nothing.err.find("none of the 2 jobs' folders"), std::string::npos) << nothing.err;
  EXPECT_FALSE(fs::exists(dir_ / "empty"));
  EXPECT_EQ(run(base + " --print-jobs --collect").exit_code, 2);
  // A start at the wall is refused once, as every job would be (it used to be a grid of failed rows whose
  // reason read "summary.json: no such file")
  const CommandResult refused = run(base + " --start-lateral 0,0.9");
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("aumer sweep: --start-lateral 0.9 puts the wheels at the wall"),
            std::string::npos)
      << refused.err;
}

TEST_F(Cli, SweepRejectsABadListInOneLineNamingTheOption) {
  for (const char* bad :
       {"--tension 1.2,abc", "--seeds 1,-2", "--lookahead 0.8,0.8", "--camera-rate 2,nan",
        // the same seed twice is one run counted as two samples (researcher tryout: --seeds 1,1 ran twice)
        "--seeds 3,1,3"}) {
    const CommandResult r = run("sweep --config " + config_ + " --out " + (dir_ / "x").string() + " " + bad);
    EXPECT_EQ(r.exit_code, 2) << bad;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    const std::string option = std::string(bad).substr(0, std::string(bad).find(' '));
    EXPECT_NE(r.err.find(option), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "x" / "runs")) << bad;
  }
}

}  // namespace

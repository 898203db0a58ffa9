// The `aumer` command line as scripts use it: exit codes, one-line errors, JSON Lines in input order.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "core/sim/ceiling_renderer.h"

namespace {

namespace fs = std::filesystem;

struct CommandResult {
  int exit_code;
  std::string out, err;
};

CommandResult run(const std::string& arguments) {
  const fs::path err_file = fs::temp_directory_path() / ("aumer_cli_err_" + std::to_string(::getpid()));
  const std::string command = std::string(AUMER_BINARY) + " " + arguments + " 2>" + err_file.string();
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

TEST_F(Cli, ThesisMethodIsSelectable) {
  const std::string path = (dir_ / "clean.png").string();
  aumer::sim::CeilingScene scene;
  scene.cross_tee_spacing_m = 0;
  cv::imwrite(path, aumer::sim::render_ceiling({}, {}, scene, aumer::sim::SensorEffects::clean()));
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
}

}  // namespace

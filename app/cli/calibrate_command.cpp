// `aumer calibrate` (checkerboard calibration, §5.7) and `aumer optics` (lens formulas, §5.4).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>

#include "app/cli/commands.h"
#include "app/cli/input_file.h"
#include "app/log/json_text.h"
#include "core/calib/calibration.h"
#include "core/calib/optics.h"

namespace aumer::app {
namespace {

namespace fs = std::filesystem;

double round_to(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

std::string camera_section(const vision::CameraIntrinsics& c) {
  std::ostringstream y;
  y << std::setprecision(10);
  // How to use it, since a config has no include (integrator tryout: appending it repeated camera:).
  y << "# Written by aumer calibrate. Copy these keys into the camera: section of an aumer configuration,\n"
    << "# keeping its source: line; on its own, this file configures the simulated camera with them.\n"
    << "camera:\n  width: " << c.width << "\n  height: " << c.height << "\n  fx: " << c.fx
    << "\n  fy: " << c.fy << "\n  cx: " << c.cx << "\n  cy: " << c.cy << "\n  distortion: ["
    << c.distortion[0] << ", " << c.distortion[1] << ", " << c.distortion[2] << ", " << c.distortion[3]
    << ", " << c.distortion[4] << "]\n";
  return y.str();
}

// ROS sensor_msgs/CameraInfo as camera_calibration_parsers writes it (plumb_bob = OpenCV's 5 coefficients).
std::string camera_info_yaml(const vision::CameraIntrinsics& c, const std::string& name) {
  std::ostringstream y;
  y << std::setprecision(10);
  const auto& d = c.distortion;
  y << "image_width: " << c.width << "\nimage_height: " << c.height << "\ncamera_name: " << name
    << "\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << c.fx << ", 0, " << c.cx << ", 0, " << c.fy
    << ", " << c.cy
    << ", 0, 0, 1]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: ["
    << d[0] << ", " << d[1] << ", " << d[2] << ", " << d[3] << ", " << d[4]
    << "]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << c.fx << ", 0, " << c.cx << ", 0, 0, " << c.fy
    << ", " << c.cy << ", 0, 0, 0, 1, 0]\n";
  return y.str();
}

// A distortion map as a colour image with iso-lines, the principal point and its maximum (Figs. 5.5–5.6).
cv::Mat draw_distortion_map(const cv::Mat& map_px, const vision::CameraIntrinsics& camera,
                            const std::string& title) {
  double max_px = 0;
  cv::minMaxLoc(map_px, nullptr, &max_px);
  cv::Mat scaled, colour;
  map_px.convertTo(scaled, CV_8U, max_px > 0 ? 255.0 / max_px : 0.0);
  cv::applyColorMap(scaled, colour, cv::COLORMAP_VIRIDIS);
  // Iso-lines at a round step giving about eight levels.
  const double raw_step = std::max(max_px / 8.0, 1e-6);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw_step)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * magnitude >= raw_step) {
      step = m * magnitude;
      break;
    }
  for (int v = 0; v + 1 < map_px.rows; ++v)
    for (int u = 0; u + 1 < map_px.cols; ++u) {
      const int level = int(map_px.at<float>(v, u) / step);
      if (level != int(map_px.at<float>(v, u + 1) / step) || level != int(map_px.at<float>(v + 1, u) / step))
        colour.at<cv::Vec3b>(v, u) = cv::Vec3b(255, 255, 255);
    }
  cv::circle(colour, cv::Point(int(camera.cx), int(camera.cy)), 6, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
  char text[160];
  std::snprintf(text, sizeof text, "%s: max %.2f px, iso-lines every %.3g px", title.c_str(), max_px, step);
  cv::putText(colour, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3,
              cv::LINE_AA);
  cv::putText(colour, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  return colour;
}

cv::Mat draw_coverage(const std::vector<std::vector<cv::Point2f>>& views, cv::Size size, cv::Size inner) {
  cv::Mat canvas(size, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int k = 1; k < 3; ++k) {
    cv::line(canvas, {size.width * k / 3, 0}, {size.width * k / 3, size.height}, cv::Scalar(220, 220, 220));
    cv::line(canvas, {0, size.height * k / 3}, {size.width, size.height * k / 3}, cv::Scalar(220, 220, 220));
  }
  for (size_t i = 0; i < views.size(); ++i) {
    cv::Mat hue(1, 1, CV_8UC3, cv::Scalar(int(180 * i / std::max<size_t>(1, views.size())), 200, 200));
    cv::cvtColor(hue, hue, cv::COLOR_HSV2BGR);
    const cv::Scalar colour(hue.at<cv::Vec3b>(0)[0], hue.at<cv::Vec3b>(0)[1], hue.at<cv::Vec3b>(0)[2]);
    const auto& c = views[i];
    const std::vector<cv::Point> outline = {c[0], c[inner.width - 1], c[c.size() - 1],
                                            c[c.size() - inner.width]};
    cv::polylines(canvas, outline, true, colour, 1, cv::LINE_AA);
    for (const auto& p : c)
      cv::circle(canvas, p, 2, colour, cv::FILLED, cv::LINE_AA);
  }
  char text[120];
  std::snprintf(text, sizeof text, "board corners of %zu views", views.size());
  cv::putText(canvas, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return canvas;
}

}  // namespace

int run_calibrate(const CalibrateOptions& options) {
  // COLSxROWS / WIDTHxHEIGHT with at most five digits each, so the numbers always fit an int.
  const std::regex size_pattern(R"(([0-9]{1,5})[xX]([0-9]{1,5}))");
  std::smatch match;
  if (!std::regex_match(options.board, match, size_pattern) || std::stoi(match[1]) < 2 ||
      std::stoi(match[2]) < 2 || std::stoi(match[1]) > 100 || std::stoi(match[2]) > 100) {
    std::fprintf(
        stderr,
        "aumer calibrate: --board must be COLSxROWS inner corners, each 2 to 100, e.g. 9x6 (got '%s')\n",
        options.board.c_str());
    return 2;
  }
  calib::BoardSpec board;
  board.inner_corners = cv::Size(std::stoi(match[1]), std::stoi(match[2]));
  board.square_m = options.square_m;
  const auto model = calib::parse_calibration_model(options.model);
  if (!model) {
    std::fprintf(stderr, "aumer calibrate: --model must be trial1, trial2 or full (got '%s')\n",
                 options.model.c_str());
    return 2;
  }
  cv::Size scale_to;
  if (!options.scale_to.empty()) {
    if (!std::regex_match(options.scale_to, match, size_pattern) || std::stoi(match[1]) < 16 ||
        std::stoi(match[2]) < 16 || std::stoi(match[1]) > 8192 || std::stoi(match[2]) > 8192) {
      std::fprintf(stderr,
                   "aumer calibrate: --scale-to must be WIDTHxHEIGHT, each 16 to 8192 pixels, e.g. 320x240 "
                   "(got '%s')\n",
                   options.scale_to.c_str());
      return 2;
    }
    scale_to = cv::Size(std::stoi(match[1]), std::stoi(match[2]));
  }
  // Where the results go is checked before the work (a bad --out used to cost the whole calibration, then
  // print nothing): an existing target must be a regular file, its directory must exist and take files.
  for (const auto& [option, path] :
       {std::pair<const char*, std::string>{"--out", options.out}, {"--camera-info", options.camera_info}}) {
    if (path.empty()) continue;
    std::error_code ec;
    const fs::file_status status = fs::symlink_status(path, ec);
    const fs::path parent = fs::path(path).has_parent_path() ? fs::path(path).parent_path() : fs::path(".");
    const char* problem = fs::exists(status) && !fs::is_regular_file(status) ? "is not a regular file"
                          : !fs::is_directory(parent, ec)                    ? "its directory does not exist"
                          : access(parent.c_str(), W_OK) != 0 ? "its directory cannot be written"
                                                              : nullptr;
    if (problem) {
      std::fprintf(stderr, "aumer calibrate: %s %s: %s\n", option, path.c_str(), problem);
      return 2;
    }
  }
  if (!options.out.empty() && !options.camera_info.empty()) {
    // One file for both would be written twice, the camera: section lost (a CLI audit).
    std::error_code ec_out, ec_info;
    const fs::path out = fs::weakly_canonical(options.out, ec_out),
                   info = fs::weakly_canonical(options.camera_info, ec_info);
    if (!ec_out && !ec_info && out == info) {
      std::fprintf(stderr, "aumer calibrate: --out %s and --camera-info %s name the same file\n",
                   options.out.c_str(), options.camera_info.c_str());
      return 2;
    }
  }
  if (std::error_code ec; !options.plots_dir.empty() && fs::exists(options.plots_dir, ec) &&
                          !fs::is_directory(options.plots_dir, ec)) {
    std::fprintf(stderr, "aumer calibrate: --plots %s: is not a directory\n", options.plots_dir.c_str());
    return 2;
  }

  std::vector<std::vector<cv::Point2f>> views;
  std::vector<std::string> used;
  nlohmann::ordered_json skipped = nlohmann::json::array();
  cv::Size image_size;
  for (const std::string& path : options.images) {
    std::string reason;
    const cv::Mat gray = read_gray_image(path, reason);
    if (gray.empty()) {
      if (reason.rfind(path + ": ", 0) == 0) reason.erase(0, path.size() + 2);  // "PATH: problem" → "problem"
    } else if (!image_size.empty() && gray.size() != image_size) {
      reason = "size " + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
               " differs from the first image's";
    } else if (!scale_to.empty() && image_size.empty() &&
               std::abs(double(scale_to.width) / gray.cols - double(scale_to.height) / gray.rows) > 1e-9) {
      // Said at the first image, not after the whole calibration (a CLI audit).
      std::fprintf(stderr, "aumer calibrate: --scale-to %s changes the aspect ratio of %dx%d (%s)\n",
                   options.scale_to.c_str(), gray.cols, gray.rows, path.c_str());
      return 2;
    } else if (auto corners = calib::find_board_corners(gray, board)) {
      image_size = gray.size();
      views.push_back(std::move(*corners));
      used.push_back(path);
      continue;
    } else {
      reason = "board not found";
    }
    std::fprintf(stderr, "aumer calibrate: skipping %s: %s\n", path.c_str(), reason.c_str());
    skipped.push_back({{"image", path}, {"reason", reason}});
  }
  nlohmann::ordered_json j;
  const calib::CalibrationResult result = calib::calibrate_camera(views, image_size, board, *model);
  if (!result.ok) {
    j["ok"] = false;
    j["error"] = result.error;
    if (result.normal_spread_deg) j["normal_spread_deg"] = *result.normal_spread_deg;  // once fitted
    j["skipped"] = skipped;
    std::cout << json_text(j) << std::endl;
    return 1;
  }
  vision::CameraIntrinsics camera = result.camera;
  if (!scale_to.empty()) {
    const double sx = double(scale_to.width) / camera.width, sy = double(scale_to.height) / camera.height;
    if (std::abs(sx - sy) > 1e-9) {
      std::fprintf(stderr, "aumer calibrate: --scale-to %s changes the aspect ratio of %dx%d\n",
                   options.scale_to.c_str(), camera.width, camera.height);
      return 2;
    }
    camera = camera.scaled(sx);  // §7.2: calibrated at 640 × 480, used at 320 × 240
  }
  // Reprojection errors are in pixels: at the operating resolution they scale with the image.
  const double rms_scale = double(camera.width) / result.camera.width;
  // An output that cannot be written (a full disk) fails the run on both channels: a script reading stdout
  // gets an "ok": false line naming the file and the problem, not silence.
  auto output_failed = [&](const std::string& what) {
    std::fprintf(stderr, "aumer calibrate: cannot write %s\n", what.c_str());
    j["ok"] = false;
    j["error"] = "cannot write " + what;
    j["skipped"] = skipped;
    std::cout << json_text(j) << std::endl;
    return 1;
  };
  std::string write_error;
  // The plots first: a run that fails on them leaves the camera files as they were.
  if (!options.plots_dir.empty()) {
    std::error_code ec;
    fs::create_directories(options.plots_dir, ec);
    if (ec) return output_failed(options.plots_dir + ": " + ec.message());
    const fs::path dir(options.plots_dir);
    const std::pair<const char*, cv::Mat> plots[] = {
        {"radial.png",
         draw_distortion_map(calib::radial_distortion_map_px(result.camera), result.camera, "radial")},
        {"tangential.png", draw_distortion_map(calib::tangential_distortion_map_px(result.camera),
                                               result.camera, "tangential")},
        {"coverage.png", draw_coverage(views, image_size, board.inner_corners)}};
    for (const auto& [name, plot] : plots)
      if (!write_image_file((dir / name).string(), plot, write_error)) return output_failed(write_error);
  }
  // The camera files together: both whole, or neither replaced.
  std::vector<FileToWrite> camera_files;
  if (!options.out.empty()) camera_files.push_back({options.out, camera_section(camera)});
  if (!options.camera_info.empty())
    camera_files.push_back({options.camera_info, camera_info_yaml(camera, "aumer")});
  if (!write_text_files(camera_files, write_error)) return output_failed(write_error);
  j["ok"] = true;
  j["images_used"] = views.size();
  j["rms_px"] = round_to(result.rms_px * rms_scale, 4);
  j["fx"] = round_to(camera.fx, 4);
  j["fy"] = round_to(camera.fy, 4);
  j["cx"] = round_to(camera.cx, 4);
  j["cy"] = round_to(camera.cy, 4);
  nlohmann::json distortion = nlohmann::json::array();
  for (double k : camera.distortion)
    distortion.push_back(round_to(k, 7));
  j["distortion"] = distortion;
  j["width"] = camera.width;
  j["height"] = camera.height;
  j["model"] = options.model;
  j["normal_spread_deg"] = *result.normal_spread_deg;
  // One standard deviation of each estimate (the thesis' Table 5.1 gives ±), at the output's size: a
  // calibration's figures without their spread read as exact (integrator tryout).
  {
    const auto& s = result.parameter_sigma;
    auto at = [&](size_t i) { return i < s.size() ? s[i] : 0.0; };
    const double px = double(camera.width) / result.camera.width;
    // What the model holds fixed has no spread: null, not 0 (review: 0 read as exact). Trial 1 fixes the
    // distortion, trial 2 its k3.
    nlohmann::json sigma_distortion = nlohmann::json::array();
    for (size_t i = 4; i < 9; ++i) {
      const bool fixed = *model == calib::CalibrationModel::kTrial1 ||
                         (*model == calib::CalibrationModel::kTrial2 && i == 8);
      sigma_distortion.push_back(fixed ? nlohmann::json() : nlohmann::json(round_to(at(i), 7)));
    }
    j["sigma"] = {{"fx", round_to(at(0) * px, 4)},
                  {"fy", round_to(at(1) * px, 4)},
                  {"cx", round_to(at(2) * px, 4)},
                  {"cy", round_to(at(3) * px, 4)},
                  {"distortion", sigma_distortion}};
  }
  if (!scale_to.empty()) {
    j["calibrated_size"] = {result.camera.width, result.camera.height};
    j["calibrated_rms_px"] = round_to(result.rms_px, 4);
  }
  nlohmann::json per_image = nlohmann::json::array();
  for (size_t i = 0; i < used.size(); ++i)
    per_image.push_back({{"image", used[i]}, {"rms_px", round_to(result.per_view_rms_px[i] * rms_scale, 4)}});
  j["per_image"] = per_image;
  j["skipped"] = skipped;
  std::cout << json_text(j) << std::endl;
  return 0;
}

int run_optics(const OpticsOptions& options) {
  calib::LensImager lens;
  lens.focal_length_m = options.focal_mm * 1e-3;
  lens.f_number = options.f_number;
  lens.pixel_pitch_m = options.pixel_um * 1e-6;
  lens.width_px = options.width;
  lens.height_px = options.height;
  lens.circle_of_confusion_m = options.coc_um * 1e-6;
  lens.subject_distance_m = options.subject_m;
  const calib::OpticsReport r = calib::compute_optics(lens);
  if (r.subject_distance_m <= lens.focal_length_m) {
    std::fprintf(stderr, "aumer optics: --subject-m %g must be farther than --focal-mm %g (%g m)\n",
                 r.subject_distance_m, options.focal_mm, lens.focal_length_m);
    return 2;
  }
  constexpr double kDeg = 180.0 / M_PI;
  nlohmann::ordered_json j;
  j["fov_diagonal_deg"] = round_to(r.fov_diagonal_rad * kDeg, 3);
  j["fov_horizontal_deg"] = round_to(r.fov_horizontal_rad * kDeg, 3);
  j["fov_vertical_deg"] = round_to(r.fov_vertical_rad * kDeg, 3);
  j["angular_resolution_deg"] = round_to(r.angular_resolution_rad * kDeg, 5);
  j["angular_resolution_rad"] = round_to(r.angular_resolution_rad, 7);
  j["hyperfocal_m"] = round_to(r.hyperfocal_m, 4);
  j["subject_distance_m"] = round_to(r.subject_distance_m, 4);
  j["depth_of_field_near_m"] = round_to(r.depth_of_field_near_m, 4);
  if (std::isinf(r.depth_of_field_far_m))
    j["depth_of_field_far_m"] = nullptr;  // infinity: JSON has no such number
  else
    j["depth_of_field_far_m"] = round_to(r.depth_of_field_far_m, 4);
  j["depth_of_focus_near_mm"] = round_to(r.depth_of_focus_near_m * 1e3, 5);
  if (std::isinf(r.depth_of_focus_far_m))
    j["depth_of_focus_far_mm"] = nullptr;  // unbounded (eq. 5.12 with c·N ≥ f)
  else
    j["depth_of_focus_far_mm"] = round_to(r.depth_of_focus_far_m * 1e3, 5);
  j["focal_plane_distance_mm"] = round_to(r.focal_plane_distance_m * 1e3, 5);
  j["focal_plane_distance_px"] = round_to(r.focal_plane_distance_px, 2);
  std::cout << json_text(j) << std::endl;
  return 0;
}

}  // namespace aumer::app

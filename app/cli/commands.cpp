// `aumer estimate`, `aumer render` and the default demo; see commands.h.
#include "app/cli/commands.h"

#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <regex>
#include <sstream>

#include "app/cli/input_file.h"
#include "app/config/config.h"
#include "app/console/overlay.h"
#include "app/log/json_text.h"
#include "core/sim/ceiling_renderer.h"

#ifndef AUMER_ASSET_DIR
#define AUMER_ASSET_DIR "assets"
#endif

namespace aumer::app {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// A wide-angle webcam's barrel distortion, for the `distorted` render preset.
constexpr std::array<double, 5> kTypicalWebcamDistortion{-0.28, 0.09, 0.0008, -0.0005, 0.0};

// Rounds to `decimals` places; dividing by an exact power of ten keeps the JSON free of binary noise.
double rounded(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

// The bundled assets (sample images, the default config): beside an installed binary first
// (PREFIX/bin/aumer reads PREFIX/share/aumer, as `cmake --install` lays them out), else the source tree this
// binary was built from. An installed aumer must not read a source tree that may have moved on or gone.
std::filesystem::path asset_directory() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path installed = self.parent_path().parent_path() / "share" / "aumer";
    if (std::filesystem::is_directory(installed / "media", ec)) return installed;
  }
  return AUMER_ASSET_DIR;
}

std::optional<AumerConfig> load_or_report(const std::string& path, const char* command) {
  ConfigResult result = load_config(path);
  if (!result.config) std::fprintf(stderr, "aumer %s: %s\n", command, result.error.c_str());
  return result.config;
}

nlohmann::ordered_json estimate_json(const std::string& image, const vision::PoseEstimate& e, double ms) {
  nlohmann::ordered_json j;
  j["image"] = image;
  j["ok"] = e.ok;
  if (e.ok) {
    j["heading_deg"] = rounded(e.heading_rad * kRadToDeg, 4);
    j["elevation_deg"] = rounded(e.elevation_rad * kRadToDeg, 4);
    j["lateral_m"] = rounded(e.lateral_m, 5);
    j["ceiling_above_camera_m"] = rounded(e.ceiling_above_camera_m, 4);
    j["vp_px"] = {rounded(e.vp_px.x(), 2), rounded(e.vp_px.y(), 2)};
    j["lines"] = e.lines;
    j["confidence"] = rounded(e.confidence, 3);
    if (e.tee_ceiling_m > 0) j["tee_ceiling_m"] = rounded(e.tee_ceiling_m, 4);
    if (e.tracked) j["tracked"] = true;
  } else {
    j["error"] = e.error;
  }
  if (std::isfinite(e.roll_offset_rad)) j["roll_offset_deg"] = rounded(e.roll_offset_rad * kRadToDeg, 3);
  j["ms"] = rounded(ms, 3);
  return j;
}

}  // namespace

int run_estimate(const EstimateOptions& options) {
  const auto config = load_or_report(options.config_path, "estimate");
  if (!config) return 2;
  const auto method =
      options.method.empty() ? config->estimator_method : vision::parse_estimator_method(options.method);
  if (!method) {
    std::fprintf(stderr, "aumer estimate: unknown --method '%s' (default, thesis, thesis-chapter)\n",
                 options.method.c_str());
    return 2;
  }
  if (options.measure_roll && vision::is_thesis(*method)) {
    std::fprintf(stderr,
                 "aumer estimate: --measure-roll needs the default method (the thesis' has no tees)\n");
    return 2;
  }
  vision::EstimatorSettings settings = config->estimator_settings();
  vision::CeilingEstimator estimator(settings);
  std::optional<vision::PoseEstimate> previous;
  for (const std::string& path : options.images) {
    std::string error;
    const cv::Mat gray = read_gray_image(path, error);  // colour is converted (step 2 of §6.5.1)
    if (gray.empty()) {
      vision::PoseEstimate failed;
      failed.error = error;
      std::cout << json_text(estimate_json(path, failed, 0.0)) << "\n";
      previous.reset();
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    vision::PoseEstimate estimate;
    if (vision::is_thesis(*method)) {
      estimate = vision::estimate_thesis(settings, gray, vision::thesis_variant(*method));
    } else if (options.track && previous && previous->ok) {
      const vision::TrackingPrior prior = previous->predict(0.0, 0.0, settings.ceiling);
      estimate = estimator.estimate(gray, &prior, options.measure_roll);
      // With --measure-roll every answer has its roll read: a tracked one has none, so it is searched again
      // in full (researcher tryout: after a level image, six rolled 3° were answered 1.4° and 95 mm off, the
      // search behind them unchecked).
      if (options.measure_roll && estimate.ok && !std::isfinite(estimate.roll_offset_rad))
        estimate = estimator.estimate(gray, nullptr, true);
    } else {
      estimate = estimator.estimate(gray, nullptr, options.measure_roll);
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::cout << json_text(estimate_json(path, estimate, ms)) << "\n";
    previous = estimate;
  }
  std::cout.flush();
  return 0;
}

int run_render(const RenderOptions& options) {
  const auto config = load_or_report(options.config_path, "render");
  if (!config) return 2;
  std::mt19937 rng(options.seed);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  const std::string& preset = options.preset;
  if (preset != "clean" && preset != "lab" && preset != "realistic" && preset != "hard" &&
      preset != "corridor" && preset != "distorted") {
    std::fprintf(stderr,
                 "aumer render: unknown --preset '%s' (clean, lab, realistic, hard, corridor, distorted)\n",
                 preset.c_str());
    return 2;
  }
  if (const std::string why = prepare_output_folder(options.out_dir); !why.empty()) {
    std::fprintf(stderr, "aumer render: cannot write to '%s': %s\n", options.out_dir.c_str(), why.c_str());
    return 2;
  }
  // An earlier render's images in this folder would sit beside this one's truth.csv without a row there
  // (researcher tryout: 6 images, then 2 into the same folder, left 4 that tools/eval-estimator could not
  // score): the images a render writes, <preset>_NNNN.png of any preset, are removed first.
  std::size_t replaced = 0;
  {
    static const std::regex kRenderImage("(clean|lab|realistic|hard|corridor|distorted)_[0-9]{4,}\\.png");
    std::error_code ec;
    std::vector<std::filesystem::path> earlier;
    for (std::filesystem::directory_iterator entry(options.out_dir, ec), end; !ec && entry != end;
         entry.increment(ec))
      if (entry->is_regular_file(ec) && std::regex_match(entry->path().filename().string(), kRenderImage))
        earlier.push_back(entry->path());
    for (const auto& path : earlier) {
      if (!std::filesystem::remove(path, ec) || ec) {
        std::fprintf(stderr,
                     "aumer render: cannot write to '%s': an earlier image, %s, cannot be removed (%s)\n",
                     options.out_dir.c_str(), path.filename().c_str(), ec.message().c_str());
        return 2;
      }
      ++replaced;
    }
  }
  // A file that cannot be written whole (a full disk) fails the run, on stderr and as an "ok": false line:
  // every file is written whole or not at all, truth.csv last, with a row for every image written.
  const std::filesystem::path out(options.out_dir);
  auto output_failed = [&](const std::string& error) {
    std::fprintf(stderr, "aumer render: cannot write %s\n", error.c_str());
    nlohmann::ordered_json failure;
    failure["ok"] = false;
    failure["out"] = options.out_dir;
    failure["error"] = "cannot write " + error;
    std::cout << json_text(failure) << "\n";
    return 1;
  };
  std::string truth = "image,heading_deg,lateral_m,elevation_deg,ceiling_above_camera_m\n";
  std::string write_error;
  {
    // The configuration the images were rendered with, ready for `aumer estimate --config`.
    vision::CameraIntrinsics camera = config->camera;
    if (preset == "distorted" && !camera.has_distortion()) camera.distortion = kTypicalWebcamDistortion;
    // 12 significant digits: the values as given (a calibrated fx of 268.0371057 was written 268.037,
    // researcher tryout), with the degrees converted from radians free of rounding noise (27.9, not
    // 27.900000000000002).
    std::ostringstream yaml;
    yaml << std::setprecision(12);
    const auto& d = camera.distortion;
    const auto& p = config->mount.position_m;
    yaml << "camera:\n  width: " << camera.width << "\n  height: " << camera.height << "\n  fx: " << camera.fx
         << "\n  fy: " << camera.fy << "\n  cx: " << camera.cx << "\n  cy: " << camera.cy
         << "\n  distortion: [" << d[0] << ", " << d[1] << ", " << d[2] << ", " << d[3] << ", " << d[4]
         << "]\nmount:\n  position_m: [" << p.x() << ", " << p.y() << ", " << p.z()
         << "]\n  pan_deg: " << config->mount.pan_rad * kRadToDeg
         << "\n  elevation_deg: " << config->mount.elevation_rad * kRadToDeg
         << "\n  roll_deg: " << config->mount.roll_rad * kRadToDeg
         << "\nscene:\n  runner_spacing_m: " << config->scene.runner_spacing_m
         << "\n  ceiling_above_camera_m: " << config->scene.ceiling_above_camera_m << "\n";
    if (!write_text_file((out / "config.yaml").string(), yaml.str(), write_error))
      return output_failed(write_error);
  }
  for (int i = 0; i < options.count; ++i) {
    // clean and lab are the simulated camera's looks; the others are the realistic one, made harder below.
    sim::CameraLook look = *sim::camera_look(preset == "clean" || preset == "lab" ? preset : "realistic");
    sim::CeilingScene& scene = look.scene;
    scene.runner_spacing_m = config->scene.runner_spacing_m;
    scene.ceiling_above_camera_m = config->scene.ceiling_above_camera_m;
    sim::SensorEffects& effects = look.effects;
    effects.seed = options.seed * 7919u + i;
    vision::CameraIntrinsics camera = config->camera;
    if (preset == "hard" || preset == "corridor") {
      effects.noise_sigma = uniform(0, 8);
      effects.blur_sigma_px = uniform(0, 1.5);
      effects.exposure = uniform(0.55, 1.35);
      effects.gradient_per_width = uniform(-0.4, 0.4);
      effects.vignetting = uniform(0, 0.4);
      effects.bloom_strength = uniform(0, 1.5);
      scene.runner_width_m = uniform(0.012, 0.03);
      scene.rects.push_back({uniform(-0.4, 0.1), 0, 0, 0, 25.0});  // a dark vent between the runners
      scene.rects.back().x_max_m = scene.rects.back().x_min_m + 0.3;
      scene.rects.back().y_min_m = uniform(1, 4);
      scene.rects.back().y_max_m = scene.rects.back().y_min_m + 0.3;
    }
    if (preset == "corridor") {
      effects.jpeg_quality = static_cast<int>(uniform(40, 90));
      effects.motion_blur_px = uniform(0, 3);
      scene.ceiling_above_camera_m *= uniform(0.9, 1.1);
      scene.rects.push_back({-0.12, 0.12, -5, 30, 35.0});  // a dark cable tray between the runners
    }
    if (preset == "distorted" && !camera.has_distortion()) camera.distortion = kTypicalWebcamDistortion;
    const double heading_rad = uniform(-12, 12) / kRadToDeg;
    const double lateral_m = uniform(-0.25, 0.25);
    vision::CameraMount mount = config->mount;
    mount.elevation_rad += uniform(-1.5, 1.5) / kRadToDeg;
    const double y_m = uniform(0, 10);
    const sim::CameraPoseInWorld pose = vision::camera_in_world({lateral_m, y_m, heading_rad}, mount);
    const cv::Mat image = sim::render_ceiling(camera, pose, scene, effects);
    char name[64];
    std::snprintf(name, sizeof name, "%s_%04d.png", preset.c_str(), i);
    if (!write_image_file((out / name).string(), image, write_error)) return output_failed(write_error);
    char row[200];
    std::snprintf(row, sizeof row, "%s,%.6f,%.6f,%.6f,%.6f\n", name, heading_rad * kRadToDeg, lateral_m,
                  pose.elevation_rad * kRadToDeg, scene.ceiling_above_camera_m);
    truth += row;
  }
  if (!write_text_file((out / "truth.csv").string(), truth, write_error)) return output_failed(write_error);
  // The result, as JSON Lines like every command's (it replaces the "wrote …" message on stderr).
  nlohmann::ordered_json summary;
  summary["ok"] = true;
  summary["out"] = options.out_dir;
  summary["preset"] = preset;
  summary["images"] = options.count;
  summary["seed"] = options.seed;
  summary["files"] = {"truth.csv", "config.yaml"};
  summary["earlier_images_removed"] = replaced;
  std::cout << json_text(summary) << "\n";
  return 0;
}

int run_demo(const std::string& out_dir) {
  const std::filesystem::path assets = asset_directory();
  const std::filesystem::path media = assets / "media";
  const auto config = load_or_report((assets / "config" / "aumer.yaml").string(), "demo");
  if (!config) return 2;
  std::vector<std::filesystem::path> images;
  std::error_code ec;
  for (std::filesystem::directory_iterator entry(media, ec), end; !ec && entry != end; entry.increment(ec))
    if (entry->path().extension() == ".png") images.push_back(entry->path());
  std::sort(images.begin(), images.end());
  if (images.empty()) {
    std::fprintf(stderr, "aumer: no sample images in %s\n", media.c_str());
    return 1;
  }
  // The overlays' directory must exist (or be made) and be a directory before anything is estimated.
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir, ec)) {
    std::fprintf(stderr, "aumer demo: cannot write overlays to '%s': %s\n", out_dir.c_str(),
                 ec ? ec.message().c_str() : "not a directory");
    return 2;
  }
  vision::CeilingEstimator estimator(config->estimator_settings());
  std::fprintf(stderr,
               "aumer: estimating the pose from %zu bundled ceiling images (aumer console drives the "
               "simulated robot)\n",
               images.size());
  int failed_writes = 0;
  std::string first_write_error;  // named in the summary: the count alone does not say what to fix
  for (const auto& path : images) {
    std::string error;
    const cv::Mat gray = read_gray_image(path.string(), error);
    if (gray.empty()) {
      vision::PoseEstimate failed;
      failed.error = error;
      std::cout << json_text(estimate_json(path.string(), failed, 0.0)) << "\n";
      std::fprintf(stderr, "  %s\n", error.c_str());
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    const vision::PoseEstimate e = estimator.estimate(gray);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::cout << json_text(estimate_json(path.string(), e, ms)) << "\n";
    const auto overlay_path = std::filesystem::path(out_dir) / path.filename();
    bool written = false;
    std::string write_error;
    try {
      written = write_image_file(overlay_path.string(),
                                 draw_estimate_overlay(gray, {config->camera, config->mount.roll_rad}, e),
                                 write_error);
    } catch (const cv::Exception& exception) {
      std::string what = exception.what();
      while (!what.empty() && std::isspace(static_cast<unsigned char>(what.back())))
        what.pop_back();  // OpenCV's messages end in a newline
      write_error = overlay_path.string() + ": " + what;
    }
    if (!written && failed_writes++ == 0) first_write_error = write_error;
    if (e.ok)
      std::fprintf(stderr,
                   "  %-28s heading %+7.2f°  lateral %+7.3f m  elevation %5.2f°  ceiling %.3f m  (%.2f ms)\n",
                   path.filename().c_str(), e.heading_rad * kRadToDeg, e.lateral_m,
                   e.elevation_rad * kRadToDeg, e.ceiling_above_camera_m, ms);
    else
      std::fprintf(stderr, "  %-28s no pose: %s\n", path.filename().c_str(), e.error.c_str());
    if (!written) std::fprintf(stderr, "  %-28s cannot write %s\n", "", write_error.c_str());
  }
  if (failed_writes > 0) {
    std::fprintf(stderr, "aumer demo: cannot write %d overlays of the %zu images to %s/ (first: %s)\n",
                 failed_writes, images.size(), out_dir.c_str(), first_write_error.c_str());
    return 1;
  }
  std::fprintf(stderr, "aumer: overlays written to %s/\n", out_dir.c_str());
  return 0;
}

}  // namespace aumer::app

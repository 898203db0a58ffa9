// `aumer vp`: Manhattan-world vanishing directions and horizon per image (CONVENTIONS.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/cli/input_file.h"
#include "app/config/config.h"
#include "app/log/json_text.h"
#include "core/vision/manhattan.h"

namespace aumer::app {

int run_vp(const VpOptions& options) {
  const ConfigResult loaded = load_config(options.config_path);
  if (!loaded.config) {
    std::fprintf(stderr, "aumer vp: %s\n", loaded.error.c_str());
    return 2;
  }
  const vision::CameraIntrinsics& camera = loaded.config->camera;
  auto round4 = [](double x) { return std::round(x * 1e4) / 1e4; };
  for (const std::string& path : options.images) {
    nlohmann::ordered_json j;
    j["image"] = path;
    std::string error;
    const cv::Mat gray = read_gray_image(path, error);
    // Every line has the same keys as `estimate`'s (a script's median of "ms" reads them all): a file that
    // is not read, or is refused before the search, took no search time.
    if (gray.empty()) {
      j["ok"] = false;
      j["error"] = error;
      j["ms"] = 0.0;
      std::cout << json_text(j) << "\n";
      continue;
    }
    if (gray.cols != camera.width || gray.rows != camera.height) {
      j["ok"] = false;
      j["error"] = "image is " + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                   " but the camera is configured for " + std::to_string(camera.width) + "x" +
                   std::to_string(camera.height);
      j["ms"] = 0.0;
      std::cout << json_text(j) << "\n";
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    const auto segments = vision::detect_line_segments(gray, 0.025 * std::hypot(gray.cols, gray.rows));
    const vision::ManhattanFrame frame = vision::estimate_manhattan_frame(segments, camera);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    j["ok"] = frame.ok;
    if (frame.ok) {
      nlohmann::json vps = nlohmann::json::array();
      for (const auto& d : frame.directions)
        vps.push_back({round4(d.x()), round4(d.y()), round4(d.z())});
      j["vps"] = vps;
      j["vertical"] = frame.vertical;
      j["support"] = frame.support;  // segments each direction explains, in the order of vps
      j["segments"] = segments.size();
      j["horizon"] = {std::round(frame.horizon.x() * 1e6) / 1e6, std::round(frame.horizon.y() * 1e6) / 1e6,
                      std::round(frame.horizon.z() * 1e3) / 1e3};
    } else {
      j["error"] = frame.error;
    }
    j["ms"] = std::round(ms * 1000) / 1000;
    std::cout << json_text(j) << "\n";
  }
  std::cout.flush();
  return 0;
}

}  // namespace aumer::app

// The `aumer` subcommands (CONVENTIONS.md "Command-line contracts"). Each returns the process exit code.
#pragma once

#include <string>
#include <vector>

namespace aumer::app {

struct EstimateOptions {
  std::string config_path;
  std::string method;  // empty: the config's estimator.method
  std::vector<std::string> images;
  bool track = false;  // treat the images as a video: each frame tracks from the previous estimate
};
int run_estimate(const EstimateOptions& options);

struct VpOptions {
  std::string config_path;
  std::vector<std::string> images;
};
int run_vp(const VpOptions& options);

struct RenderOptions {
  std::string config_path;
  std::string out_dir;
  std::string preset = "realistic";  // clean | realistic | hard | corridor | distorted
  int count = 10;
  unsigned seed = 1;
};
int run_render(const RenderOptions& options);

struct CalibrateOptions {
  std::string board;  // COLSxROWS inner corners
  double square_m = 0.0;
  std::string out, camera_info, plots_dir;
  std::string model = "full";  // trial1 | trial2 | full
  std::string scale_to;        // WIDTHxHEIGHT of the operating resolution
  std::vector<std::string> images;
};
int run_calibrate(const CalibrateOptions& options);

struct OpticsOptions {
  double focal_mm = 4.5, f_number = 2.2, pixel_um = 5.6;
  int width = 640, height = 480;
  double coc_um = 0.0;     // 0: one pixel
  double subject_m = 0.0;  // 0: the hyperfocal distance
};
int run_optics(const OpticsOptions& options);

// No subcommand: the estimator over the bundled sample images, results printed and overlays written.
int run_demo(const std::string& out_dir);

}  // namespace aumer::app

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

// No subcommand: the estimator over the bundled sample images, results printed and overlays written.
int run_demo(const std::string& out_dir);

}  // namespace aumer::app

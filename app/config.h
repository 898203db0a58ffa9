// The aumer configuration file (CONVENTIONS.md "Configuration file"): schema, defaults and validation.
#pragma once

#include <optional>
#include <string>

#include "core/vision/ceiling_estimator.h"

namespace aumer::app {

struct AumerConfig {
  vision::CameraIntrinsics camera;
  vision::CameraMount mount;
  vision::CeilingModel scene;
  std::string estimator_method = "default";
  double lookahead_m = 1.2;
  double elevation_search_deg = 10.0;

  vision::EstimatorSettings estimator_settings() const;
};

struct ConfigResult {
  std::optional<AumerConfig> config;
  std::string error;  // names the file and the key when config is empty
};

// Parses YAML text; `origin` names the source in errors (a file path or "<string>").
ConfigResult parse_config(const std::string& yaml_text, const std::string& origin);
// Reads and parses a file. An empty path gives the built-in defaults (the thesis rig).
ConfigResult load_config(const std::string& path);

}  // namespace aumer::app

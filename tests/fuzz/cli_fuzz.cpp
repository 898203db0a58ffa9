// libFuzzer target: the `aumer` command-line parser (app/cli) fed arbitrary arguments (the input split at NUL
// bytes into argv). It only parses: no command runs. It must never crash or throw; a parse that ends the run
// gives exit 0 with help text or exit 2 with one line naming the problem; a parse that would run a command
// holds only finite numbers inside their documented ranges.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/cli/cli.h"

namespace {

bool in(double x, double lo, double hi) {
  return std::isfinite(x) && x >= lo && x <= hi;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args{"aumer"};
  std::string current;
  for (std::size_t i = 0; i < size && args.size() < 64; ++i) {
    if (data[i] == 0) {
      args.push_back(current);
      current.clear();
    } else {
      current.push_back(static_cast<char>(data[i]));
    }
  }
  if (!current.empty() || size == 0) args.push_back(current);
  std::vector<const char*> argv;
  for (const std::string& a : args)
    argv.push_back(a.c_str());
  const aumer::app::CommandLine line =
      aumer::app::parse_command_line(static_cast<int>(argv.size()), argv.data());
  if (line.exit_code) {
    if (*line.exit_code == 0 && line.help.empty()) std::abort();
    if (*line.exit_code == 2 && (line.error.empty() || line.error.find('\n') != std::string::npos ||
                                 line.error.rfind("aumer", 0) != 0))
      std::abort();  // one line, naming the command
    if (*line.exit_code != 0 && *line.exit_code != 2) std::abort();
    return 0;
  }
  const auto& s = line.sim;
  if (!in(s.distance_m, 1e-12, 1000) || !in(s.speed_mps, 1e-12, aumer::app::largest_speed_option_mps()) ||
      !in(s.tension_m, 0.05, 10) || !in(s.lookahead_m, 0.1, 10) || !in(s.lateral_target_m, -1, 1) ||
      !in(s.start_lateral_m, -1, 1) || !in(s.start_heading_deg, -180, 180) ||
      !in(s.camera_rate_hz, 0.1, 240) || !in(s.latency_s, 0, 5) || !in(s.radius_error, -0.1, 0.1) ||
      !in(s.wheelbase_error, -0.1, 0.1) || !in(s.slip, 0, 0.5) || !in(s.encoder_noise_counts, 0, 1000))
    std::abort();
  const auto& o = line.optics;
  if (!in(o.focal_mm, 1e-12, 1000) || !in(o.f_number, 1e-12, 128) || !in(o.pixel_um, 1e-12, 100) ||
      o.width < 1 || o.height < 1 || !in(o.coc_um, 0, 1000) || !in(o.subject_m, 0, 1e6))
    std::abort();
  if (!in(line.console.duration_s, 0, 1e6) || !in(line.devices_watch_s, 0, 1e6)) std::abort();
  if (line.render.count < 1 || line.render.count > 100000) std::abort();
  if (line.command == aumer::app::Command::kCalibrate && !in(line.calibrate.square_m, 1e-12, 10))
    std::abort();
  return 0;
}

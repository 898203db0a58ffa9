// The `aumer` subcommands (CONVENTIONS.md "Command-line contracts"). Each returns the process exit code.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/config/config.h"

namespace aumer::app {

struct EstimateOptions {
  std::string config_path;
  std::string method;  // empty: the config's estimator.method
  std::vector<std::string> images;
  bool track = false;         // treat the images as a video: each frame tracks from the previous estimate
  bool measure_roll = false;  // CeilingEstimator::estimate's measure_roll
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

struct SimOptions {
  std::string config_path, out_dir;
  double distance_m = 13.2, speed_mps = 0.23;   // the thesis experiment (§7.3)
  double tension_m = 1.524, lookahead_m = 1.2;  // Cardinal-spline tracker (§6.6; used once it lands)
  double lateral_target_m = 0.0, start_lateral_m = 0.0, start_heading_deg = 0.0;
  double camera_rate_hz = 2.0, latency_s = 0.5;  // the thesis' camera: 2 frames/s, ~0.5 s (§7.2, §7.3.2)
  unsigned seed = 1;
  // Odometry error model (§2.2.1, §7.3.1): right/left wheel radius difference, wheelbase error, slip.
  double radius_error = 0.002, wheelbase_error = 0.005, slip = 0.003, encoder_noise_counts = 1.0;
  double mount_roll_error_deg = 0.0;  // SimSetup::mount_roll_error_rad
  std::string controller = "spline";  // spline (§6.6) | pure-pursuit | thesis-spline (listing C.3)
  std::string feedback = "ekf";  // ekf (the team's filter) | vision (the last frame's pose, as the thesis)
  // realistic (webcam effects, lit corridor) | clean (even light) | lab (even light, the thesis' lab); when
  // not named, the config's camera.source (sim, sim:clean, sim:lab) decides.
  std::string camera = "realistic";
  // aumer (the options' defaults and the config's estimator and gains) | thesis (the experiment as it ran:
  // thesis estimator, thesis-spline, the listing's gains, vision feedback, the lab camera).
  std::string preset = "aumer";
  std::vector<std::string> given;  // the options named on the command line: they override the preset
};
int run_sim(const SimOptions& options);
// What aumer sim runs with under `preset` (aumer or thesis) when no option is named: the defaults an
// aumer sweep fills its unswept parameters with.
SimOptions sim_options_for_preset(const std::string& preset);
// Under --preset aumer, the options not named on the command line take the config's control values (speed,
// tension, look-ahead, lateral target, controller, feedback); see sim_command.cpp.
void apply_config_options(SimOptions& o, const AumerConfig& config);
// The settings a run of `o` takes, as `aumer sim` resolves them before it runs: its preset, then the config's
// control values for what is not named, the camera's look, and the checks of the speed and the lateral
// positions against the config's vehicle. `o` and `config` become the run's; empty when they are a run, else
// why not (one line, without the command's name).
std::string resolve_sim_settings(SimOptions& o, AumerConfig& config);
// The run's settings that come from its preset, its config and the options by word, under the keys of
// summary.json: preset, controller, feedback, estimator (and thesis_runner_pair_check for a thesis
// method), camera, lateral_target_m and gains. `aumer sweep --collect` expects them of every job's run.
nlohmann::ordered_json recorded_settings(const SimOptions& o, const AumerConfig& config);

// `aumer sweep`: the grid of `aumer sim` parameters × seeds (empty lists: the sim's default), each job the
// real `aumer sim`, up to `jobs` at once (0: one per core).
struct SweepOptions {
  std::string config_path, out_dir;
  std::vector<double> tension_m, lookahead_m, camera_rate_hz, latency_s, speed_mps, start_lateral_m,
      start_heading_deg;
  std::vector<unsigned> seeds;
  double distance_m = 13.2;
  std::string camera = "realistic", feedback = "ekf", controller = "spline";
  std::string preset = "aumer";    // as aumer sim: thesis sets what --camera/--feedback/--controller do not
  std::vector<std::string> given;  // the options named on the command line
  int jobs = 0;
  bool print_jobs = false;  // write the jobs as command lines (GNU parallel, Slurm) instead of running them
  bool collect = false;     // build the table from the runs already in --out (run elsewhere)
};
int run_sweep(const SweepOptions& options);
// What a heatmap cell says of its runs: "OK/RUNS ok", and when some ok runs have no value of the metric (the
// settled heading RMS of a run under 4 m), how many have one ("N with data", or "no data"), over which the
// cell's mean is taken. It never counts ok runs as failed (researcher tryout: "0/1 ok" over a row ok = 1).
std::vector<std::string> heatmap_cell_counts(int runs, int ok, int with_data);

// The §7.3 figures of an `aumer sim` output directory: trajectory.png and heading.png.
int run_plot(const std::string& dir);

// `aumer devices [--watch S]`: one JSON line per USB camera or serial bridge, then arrival/removal events.
int run_devices(double watch_s);

// No subcommand: the estimator over the bundled sample images, results printed and overlays written.
int run_demo(const std::string& out_dir);

}  // namespace aumer::app

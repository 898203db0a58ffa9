// See cli.h.
#include "app/cli/cli.h"

#include <CLI/CLI.hpp>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <type_traits>

#include "app/config/config.h"
#include "app/version/version.h"
#include "core/model/drive_train.h"
#include "firmware/protocol.h"

namespace aumer::app {
namespace {

constexpr const char* kCheckedNumber = "checked-number";

// An option's allowed values: [min, max] (or (min, max] with min_open), whole numbers when `integer`.
struct Bounds {
  double min, max;
  bool min_open = false;
  const char* unit = "";
  const char* why = "";  // where the limit comes from, when it is not obvious
};

std::string readable(double x) {
  char text[32];
  // Whole numbers in full (a seed's bound read "4.29497e+09": researcher tryout), others to 6 digits.
  if (x == std::floor(x) && std::abs(x) < 1e15)
    std::snprintf(text, sizeof text, "%.0f", x);
  else
    std::snprintf(text, sizeof text, "%.6g", x);
  return text;
}

std::string range_text(const Bounds& b) {
  std::string text =
      (b.min_open ? "greater than " : "at least ") + readable(b.min) + " and at most " + readable(b.max);
  if (*b.unit) text += std::string(" ") + b.unit;
  if (*b.why) text += std::string(" (") + b.why + ")";
  return text;
}

// The one validator every numeric option goes through: the text must be a finite number (a whole one for
// integer options) inside the bounds. CLI11 puts the option's name in front of the message.
CLI::Validator checked_number(const Bounds& b, bool integer) {
  CLI::Validator validator(
      [b, integer](std::string& text) -> std::string {
        const char* begin = text.c_str();
        char* end = nullptr;
        errno = 0;
        const double value = std::strtod(begin, &end);
        if (text.empty() || end == begin || *end != '\0') return "'" + text + "' is not a number";
        if (!std::isfinite(value)) return "must be a finite number, not '" + text + "'";
        if (integer && (value != std::floor(value) || text.find_first_of(".eEpPxX") != std::string::npos))
          return "must be a whole number, not '" + text + "'";
        if ((b.min_open ? !(value > b.min) : !(value >= b.min)) || !(value <= b.max))
          return text + " is out of range: must be " + range_text(b);
        return {};
      },
      std::string(b.min_open ? "(" : "[") + readable(b.min) + ", " + readable(b.max) + "]", kCheckedNumber);
  return validator;
}

template <typename T>
CLI::Option* number(CLI::App* command, const std::string& name, T& value, const std::string& help,
                    const Bounds& bounds) {
  static_assert(std::is_arithmetic_v<T>);
  return command->add_option(name, value, help)->check(checked_number(bounds, std::is_integral_v<T>));
}

// A comma-separated list of numbers, each through the same validator.
template <typename T>
CLI::Option* numbers(CLI::App* command, const std::string& name, std::vector<T>& values,
                     const std::string& help, const Bounds& bounds) {
  static_assert(std::is_arithmetic_v<T>);
  return command->add_option(name, values, help)
      ->delimiter(',')
      ->check(checked_number(bounds, std::is_integral_v<T>));
}
constexpr Bounds kSeed{0, 4294967295.0};

// Builds the whole command line into `app`, storing values into `line`.
struct Subcommands {
  CLI::App *estimate, *vp, *render, *calibrate, *optics, *sim, *sweep, *plot, *console, *devices, *demo;
};

Subcommands build(CLI::App& app, CommandLine& line) {
  app.set_help_all_flag("--help-all", "Show help for every subcommand");
  app.set_version_flag("--version", std::string("aumer ") + version(),
                       "Print the version and the git commit it was built from");
  Subcommands s{};

  EstimateOptions& estimate = line.estimate;
  s.estimate = app.add_subcommand("estimate", "Vision pose estimate from single ceiling images (§6.5)");
  s.estimate->add_option("--config", estimate.config_path, "Configuration file (YAML)")->required();
  s.estimate->add_option("--method", estimate.method,
                         "default | thesis (the ten steps of §6.5.1 as the thesis ran them: listing C.3, "
                         "Homography.m) | thesis-chapter (§6.5.1's text: 15 % threshold and thinning)");
  s.estimate->add_flag("--track", estimate.track, "Treat the images as consecutive video frames and track");
  s.estimate->add_flag(
      "--measure-roll", estimate.measure_roll,
      "Measure the camera's roll beyond mount.roll_deg from the cross tees (roll_offset_deg; "
      "an image showing more than 1°, or no clear tees, is refused): to set mount.roll_deg");
  s.estimate->add_option("images", estimate.images, "Images of the ceiling")->required();

  VpOptions& vp = line.vp;
  s.vp = app.add_subcommand("vp", "Manhattan-world vanishing points and horizon of any scene (§8.2)");
  s.vp->add_option("--config", vp.config_path, "Configuration file (only camera: is read)")->required();
  s.vp->add_option("images", vp.images, "Images")->required();

  RenderOptions& render = line.render;
  s.render = app.add_subcommand("render", "Render synthetic ceiling images with their true poses");
  s.render->add_option("--config", render.config_path, "Configuration file (camera, mount, scene)");
  s.render->add_option("--out", render.out_dir, "Output directory")->required();
  s.render->add_option("--preset", render.preset, "clean | lab | realistic | hard | corridor | distorted");
  number(s.render, "--count", render.count, "Number of images", {1, 100000});
  number(s.render, "--seed", render.seed, "Random seed", kSeed);

  CalibrateOptions& calibrate = line.calibrate;
  s.calibrate = app.add_subcommand("calibrate", "Checkerboard camera calibration (§5.7)");
  s.calibrate->add_option("--board", calibrate.board, "Inner corners, COLSxROWS (e.g. 9x6)")->required();
  number(s.calibrate, "--square", calibrate.square_m, "Square size, metres", {0, 10, true, "m"})->required();
  s.calibrate->add_option("--out", calibrate.out, "Write the camera: section of the config here");
  s.calibrate->add_option("--camera-info", calibrate.camera_info, "Write a ROS camera_info YAML here");
  s.calibrate->add_option("--model", calibrate.model,
                          "trial1 (f, principal point; Table 5.1) | trial2 (+ k1 k2 p1 p2) | full (+ k3; the "
                          "default)");
  s.calibrate->add_option("--scale-to", calibrate.scale_to,
                          "Rescale the result to WIDTHxHEIGHT (e.g. 320x240)");
  s.calibrate->add_option("--plots", calibrate.plots_dir,
                          "Write radial.png, tangential.png, coverage.png here");
  s.calibrate->add_option("images", calibrate.images, "Checkerboard images")->required();

  OpticsOptions& optics = line.optics;
  s.optics = app.add_subcommand("optics", "Lens formulas of §5.4 (defaults: the thesis lens and imager)");
  number(s.optics, "--focal-mm", optics.focal_mm, "Focal length, mm", {0.1, 1000, false, "mm"});
  number(s.optics, "--f-number", optics.f_number, "Focal ratio N = f/D", {0, 128, true});
  number(s.optics, "--pixel-um", optics.pixel_um, "Pixel pitch, µm", {0, 100, true, "µm"});
  number(s.optics, "--width", optics.width, "Imager width, pixels", {1, 100000, false, "pixels"});
  number(s.optics, "--height", optics.height, "Imager height, pixels", {1, 100000, false, "pixels"});
  // Above 0: left out, they take their defaults; 0 given was taken as the default without a word (a CLI
  // audit).
  number(s.optics, "--coc-um", optics.coc_um, "Circle of confusion, µm (default: one pixel)",
         {0, 1000, true, "µm"});
  number(s.optics, "--subject-m", optics.subject_m, "Focus distance, m (default: hyperfocal)",
         {0, 1e6, true, "m"});

  SimOptions& simo = line.sim;
  // Here the fastest any config allows; the config's own top speed is checked once it is read
  // (speed_above_top: this bound was the built-in vehicle's 0.259 m/s, refusing 0.27 on a config whose top
  // speed was 0.273).
  static const std::string speed_why =
      "the motor board's largest wheel speed, 3.16 rad/s, on the largest wheel a config takes, 1 m; the "
      "config's own top speed is checked once it is read";
  const Bounds speed{0, largest_speed_option_mps(), true, "m/s", speed_why.c_str()};
  s.sim =
      app.add_subcommand("sim", "Headless closed-loop run of the simulated robot (faster than real time)");
  s.sim->add_option("--config", simo.config_path, "Configuration file (YAML)")->required();
  s.sim->add_option("--out", simo.out_dir, "Output directory (trajectory.csv, summary.json)")->required();
  number(s.sim, "--distance", simo.distance_m, "Distance to drive, m (13.2)", {0, 1000, true, "m"});
  number(s.sim, "--speed", simo.speed_mps,
         "Driving speed, m/s (control.speed_mps: 0.23); at most the config's top speed, "
         "vehicle.max_wheel_speed_radps x vehicle.wheel_radius_m",
         speed);
  number(s.sim, "--tension", simo.tension_m, "Cardinal-spline tension, m (control.tension_m: 1.524)",
         {0.05, 10, false, "m"});
  number(s.sim, "--lookahead", simo.lookahead_m, "Look-ahead distance, m (control.lookahead_m: 1.2)",
         {0.1, 10, false, "m"});
  number(s.sim, "--lateral-target", simo.lateral_target_m,
         "Desired lateral position, m (control.lateral_target_m: 0); the wheels must clear the walls: "
         "|x| < 1 m - the half-wheelbase (0.794 m)",
         {-1, 1, false, "m", "inside the 2 m corridor"});
  number(s.sim, "--start-lateral", simo.start_lateral_m,
         "Initial lateral position, m (0); the wheels must clear the walls: |x| < 1 m - the half-wheelbase "
         "(0.794 m)",
         {-1, 1, false, "m", "inside the 2 m corridor"});
  number(s.sim, "--start-heading", simo.start_heading_deg, "Initial heading, degrees (0)",
         {-180, 180, false, "degrees"});
  number(s.sim, "--camera-rate", simo.camera_rate_hz,
         "Camera frames per second (2, the thesis' rate; not camera.rate_hz)", {0.1, 240, false, "Hz"});
  number(s.sim, "--latency", simo.latency_s,
         "Capture-to-delivery latency, s (0.5, the thesis'; not camera.latency_s)", {0, 5, false, "s"});
  number(s.sim, "--seed", simo.seed, "Random seed (1)", kSeed);
  number(s.sim, "--radius-error", simo.radius_error, "Right minus left wheel radius, relative (0.002)",
         {-0.1, 0.1});
  number(s.sim, "--wheelbase-error", simo.wheelbase_error, "Wheelbase error, relative (0.005)", {-0.1, 0.1});
  number(s.sim, "--slip", simo.slip, "Wheel slip, standard deviation of the fraction lost (0.003)", {0, 0.5});
  number(s.sim, "--encoder-noise", simo.encoder_noise_counts, "Encoder read jitter, counts (1)",
         {0, 1000, false, "counts"});
  number(s.sim, "--mount-roll-error", simo.mount_roll_error_deg,
         "The simulated camera's roll beyond mount.roll_deg, degrees (0): a bracket the config does not know",
         {-20, 20, false, "degrees"});
  s.sim->add_option(
      "--controller", simo.controller,
      "spline (guarded Cardinal spline, §6.6) | pure-pursuit | thesis-spline (listing C.3); default: "
      "control.controller");
  s.sim
      ->add_option("--preset", simo.preset,
                   "aumer (default) | thesis: the thesis experiment as it ran (its estimator, controller and "
                   "gains, vision feedback, the lab camera, 2 Hz, 0.5 s); other options override it")
      ->check(CLI::IsMember({"aumer", "thesis"}));
  s.sim->add_option("--feedback", simo.feedback,
                    "ekf | vision (the last frame's pose, as the thesis); default: control.feedback");
  s.sim->add_option(
      "--camera", simo.camera,
      "realistic (webcam noise, blur, lights) | clean (even light) | lab (even light and light "
      "walls, as the thesis' lab); default: the config's camera.source (sim, sim:clean, sim:lab)");

  SweepOptions& sweep = line.sweep;
  s.sweep = app.add_subcommand(
      "sweep", "A grid of aumer sim parameters x seeds on every core: one table (CSV, JSON Lines), heatmaps");
  s.sweep->add_option("--config", sweep.config_path, "Configuration file (YAML), every job's")->required();
  s.sweep
      ->add_option("--out", sweep.out_dir, "Output directory (sweep.csv, sweep.jsonl, heatmap_*.png, runs/)")
      ->required();
  const std::string list = ", a comma-separated list (default: the aumer sim default)";
  numbers(s.sweep, "--tension", sweep.tension_m, "Cardinal-spline tension, m" + list, {0.05, 10, false, "m"});
  numbers(s.sweep, "--lookahead", sweep.lookahead_m, "Look-ahead distance, m" + list, {0.1, 10, false, "m"});
  numbers(s.sweep, "--camera-rate", sweep.camera_rate_hz, "Camera frames per second" + list,
          {0.1, 240, false, "Hz"});
  numbers(s.sweep, "--latency", sweep.latency_s, "Capture-to-delivery latency, s" + list, {0, 5, false, "s"});
  numbers(s.sweep, "--speed", sweep.speed_mps,
          "Driving speed, m/s" + list + "; at most the config's top speed", speed);
  numbers(s.sweep, "--start-lateral", sweep.start_lateral_m, "Initial lateral position, m" + list,
          {-1, 1, false, "m", "inside the 2 m corridor"});
  numbers(s.sweep, "--start-heading", sweep.start_heading_deg, "Initial heading, degrees" + list,
          {-180, 180, false, "degrees"});
  numbers(s.sweep, "--seeds", sweep.seeds, "Random seeds, a comma-separated list (default: 1)", kSeed);
  number(s.sweep, "--distance", sweep.distance_m, "Distance each run drives, m (13.2)", {0, 1000, true, "m"});
  s.sweep
      ->add_option("--camera", sweep.camera,
                   "realistic | clean | lab (as aumer sim; default: the config's camera.source, or lab "
                   "under --preset thesis)")
      ->check(CLI::IsMember({"realistic", "clean", "lab"}));
  s.sweep->add_option("--feedback", sweep.feedback, "ekf | vision (as aumer sim)")
      ->check(CLI::IsMember({"ekf", "vision"}));
  s.sweep
      ->add_option("--controller", sweep.controller, "spline | pure-pursuit | thesis-spline (as aumer sim)")
      ->check(CLI::IsMember({"spline", "pure-pursuit", "thesis-spline"}));
  s.sweep
      ->add_option(
          "--preset", sweep.preset,
          "aumer (default) | thesis (as aumer sim): the unswept parameters are the preset's, and the "
          "options named here override it")
      ->check(CLI::IsMember({"aumer", "thesis"}));
  number(s.sweep, "--jobs", sweep.jobs, "Jobs at once (0: one per core)", {0, 1024});
  CLI::Option* print_jobs = s.sweep->add_flag(
      "--print-jobs", sweep.print_jobs,
      "Write the jobs as command lines (for GNU parallel or a Slurm array) and run nothing");
  s.sweep
      ->add_flag("--collect", sweep.collect,
                 "Run nothing: build the table and heatmaps from the runs already in --out")
      ->excludes(print_jobs);
  s.plot = app.add_subcommand("plot", "Write trajectory.png and heading.png for an aumer sim run");
  s.plot->add_option("dir", line.plot_dir, "The --out directory of aumer sim")->required();

  ConsoleOptions& console = line.console;
  s.console = app.add_subcommand(
      "console",
      "The operator console (GLFW + Dear ImGui); with no hardware configured, the simulated robot");
  s.console->add_option("--config", console.config_path,
                        "Configuration file (YAML; default: the thesis rig)");
  s.console->add_option("--log", console.log_dir, "Write session.csv and session.mcap here");
  s.console->add_flag("--headless", console.headless, "Run the engine without a window");
  s.console->add_option(
      "--script", console.script_path,
      "Scripted operator input, headless: lines of 'TIME_S ACTION [ARGS]' (key-down up, start, ...)");
  number(s.console, "--duration", console.duration_s, "Quit after this many seconds (0: when stopped)",
         {0, 1e6, false, "s"});
  number(s.console, "--foxglove", console.foxglove_port,
         "Serve the session log's channels live on this port (Foxglove WebSocket, localhost; clients watch)",
         {1, 65535, false, ""});
  s.console->add_flag("--auto", console.start_auto,
                      "Headless: start autonomous driving once the pose is known");
  s.console
      ->add_option("--clock", console.clock,
                   "real (default) | sim: with --headless, the simulated robot in simulated time, as fast as "
                   "the computer allows (deterministic; script times are simulated seconds)")
      ->check(CLI::IsMember({"real", "sim"}));

  s.devices = app.add_subcommand("devices", "USB cameras and USB-serial bridges, with their device nodes");
  number(s.devices, "--watch", line.devices_watch_s,
         "Then report arrivals and removals for this many seconds", {0, 1e6, false, "s"});

  s.demo = app.add_subcommand("demo", "Estimate the bundled sample images and write overlays");
  s.demo->add_option("--out", line.demo_out, "Where to write the overlay images");
  return s;
}

}  // namespace

double largest_speed_option_mps() {
  return protocol::kMaxSpeedRefMradps * 1e-3 * kLargestWheelRadiusM;
}

CommandLine parse_command_line(int argc, const char* const* argv) {
  CommandLine line;
  CLI::App app{"aumer: vision-guided indoor mobile robot (ceiling-line localisation)"};
  const Subcommands s = build(app, line);
  // A list with an empty element ("--tension 1,,2") would lose it without a word: the parser drops empty
  // items. The lists are checked as typed.
  std::vector<std::string> lists;
  for (const CLI::App* sub : app.get_subcommands({}))
    for (const CLI::Option* option : sub->get_options())
      if (option->get_delimiter() == ',') lists.push_back(option->get_name());
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    for (const std::string& name : lists) {
      std::string value;
      if (arg == name && i + 1 < argc)
        value = argv[i + 1];
      else if (arg.rfind(name + "=", 0) == 0)
        value = arg.substr(name.size() + 1);
      else
        continue;
      if (!value.empty() &&
          (value.find(",,") != std::string::npos || value.front() == ',' || value.back() == ',')) {
        // Named as every other usage error is: by the subcommand (the lists are sweep's).
        line.error = std::string("aumer") + (argc > 1 ? std::string(" ") + argv[1] : std::string()) + ": " +
                     name + " '" + value + "' has an empty element (see --help)";
        line.exit_code = 2;
        return line;
      }
    }
  }
  // An option the subcommand does not have is named before anything it lacks: `estimate --bogus x.png`
  // said "--config is required", which sends the user to the wrong argument (CLI11 checks the requirements
  // before the extras). Long and short options are looked up in the subcommand (the top level's are not
  // taken after it, but for help); an option's value is skipped (`--start-lateral -0.3`), and the arguments
  // after "--" are the positionals'.
  // A first word that is no command is named as such, with --help or without: `aumer replay --help` printed
  // the top level's help and exited 0, and `aumer replay log1` said "not expected: log1 replay" (a CLI
  // audit).
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CLI::App* candidate : app.get_subcommands({})) {
      known |= candidate->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + candidate->get_name();
    }
    if (!known) {
      line.error =
          std::string("aumer: unknown command '") + argv[1] + "' (the commands: " + names + "; see --help)";
      for (char& c : line.error)
        if (c == '\n' || c == '\r') c = ' ';
      line.exit_code = 2;
      return line;
    }
  }
  if (argc > 1) {
    const CLI::App* sub = nullptr;
    for (const CLI::App* candidate : app.get_subcommands({}))
      if (candidate->get_name() == argv[1]) sub = candidate;
    for (int i = 2; sub && i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--") break;
      const bool long_option = arg.rfind("--", 0) == 0;
      const bool short_option = !long_option && arg.size() >= 2 && arg[0] == '-' &&
                                std::isalpha(static_cast<unsigned char>(arg[1]));
      if (!long_option && !short_option) continue;
      const std::string name = long_option ? arg.substr(0, arg.find('=')) : arg.substr(0, 2);
      if (name == "--help" || name == "-h" || name == "--help-all") continue;
      const CLI::Option* option = sub->get_option_no_throw(name);
      if (option == nullptr) {
        line.error = "aumer " + sub->get_name() + ": unknown option '" + arg.substr(0, arg.find('=')) +
                     "' (see --help)";
        for (char& c : line.error)
          if (c == '\n' || c == '\r') c = ' ';
        line.exit_code = 2;
        return line;
      }
      const bool value_attached = long_option ? arg.find('=') != std::string::npos : arg.size() > 2;
      if (option->get_expected_min() > 0 && !value_attached) ++i;  // its value, whatever it looks like
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    line.help = app.help();
    line.exit_code = 0;
    return line;
  } catch (const CLI::CallForVersion& e) {
    line.help = std::string(e.what()) + "\n";
    line.exit_code = 0;
    return line;
  } catch (const CLI::CallForAllHelp&) {
    line.help = app.help("", CLI::AppFormatMode::All);
    line.exit_code = 0;
    return line;
  } catch (const CLI::ParseError& e) {
    std::string where = "aumer";
    for (const auto* sub : app.get_subcommands())
      where += " " + sub->get_name();
    line.error = where + ": " + e.what() + " (see --help)";
    // A mistyped option reads better named as such than as CLI11's reversed list of what was not expected
    // ("not expected: 2 --tensoin": researcher tryout).
    if (dynamic_cast<const CLI::ExtrasError*>(&e)) {
      const std::vector<CLI::App*> parsed = app.get_subcommands();
      for (int i = 1; i < argc && !parsed.empty(); ++i) {
        const std::string arg = argv[i];
        if (arg.rfind("--", 0) != 0 || arg == "--") continue;
        const std::string name = arg.substr(0, arg.find('='));
        if (parsed.back()->get_option_no_throw(name) == nullptr && app.get_option_no_throw(name) == nullptr) {
          line.error = where + ": unknown option '" + name + "' (see --help)";
          break;
        }
      }
    }
    for (char& c : line.error)
      if (c == '\n' || c == '\r') c = ' ';  // one line, whatever the argument held
    line.exit_code = 2;
    return line;
  }
  const std::pair<CLI::App*, Command> commands[] = {
      {s.estimate, Command::kEstimate},   {s.vp, Command::kVp},         {s.render, Command::kRender},
      {s.calibrate, Command::kCalibrate}, {s.optics, Command::kOptics}, {s.sim, Command::kSim},
      {s.sweep, Command::kSweep},         {s.plot, Command::kPlot},     {s.console, Command::kConsole},
      {s.devices, Command::kDevices}};
  for (const auto& [sub, command] : commands)
    if (sub->parsed()) line.command = command;
  // An empty argument is never a file, a directory or a value (an unset shell variable in --out "$DIR"):
  // `--out ''` used to write trajectory.csv into the working directory over what was there, and
  // `--config ''` ran on the built-in defaults.
  for (const auto& [sub, command] : commands) {
    if (!sub->parsed()) continue;
    for (const CLI::Option* option : sub->get_options()) {
      for (const std::string& value : option->results()) {
        if (!value.empty()) continue;
        const std::string name = option->get_name().empty() ? "argument" : option->get_name();
        line.error = "aumer " + sub->get_name() + ": " + name + " is empty (see --help)";
        line.exit_code = 2;
        return line;
      }
    }
  }
  if (s.sim->parsed())
    for (const CLI::Option* option : s.sim->get_options())
      if (option->count() > 0) line.sim.given.push_back(option->get_name());
  if (s.sweep->parsed())
    for (const CLI::Option* option : s.sweep->get_options())
      if (option->count() > 0) line.sweep.given.push_back(option->get_name());
  return line;
}

std::vector<std::string> numeric_options_without_bounds() {
  CommandLine line;
  CLI::App app;
  build(app, line);
  std::vector<std::string> missing;
  for (const CLI::App* sub : app.get_subcommands({})) {
    for (const CLI::Option* option : sub->get_options()) {
      const std::string type = option->get_type_name();
      const bool numeric = type.rfind("FLOAT", 0) == 0 || type.rfind("INT", 0) == 0 ||
                           type.rfind("UINT", 0) == 0 || type.rfind("NUMBER", 0) == 0;
      bool checked = false;
      try {
        checked = const_cast<CLI::Option*>(option)->get_validator(kCheckedNumber) != nullptr;
      } catch (const CLI::OptionNotFound&) {
      }
      if (numeric && !checked) missing.push_back(sub->get_name() + " " + option->get_name());
    }
  }
  return missing;
}

}  // namespace aumer::app

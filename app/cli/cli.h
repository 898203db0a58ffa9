// The `aumer` command line: every subcommand's options, parsed and checked, without running anything
// (main.cpp runs the command; tests/fuzz/cli_fuzz.cpp feeds it arbitrary arguments). Every numeric option is
// read through one checked-number validator: finite, within the option's stated range, named in the error.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/console/console_command.h"

namespace aumer::app {

enum class Command {
  kDemo,
  kEstimate,
  kVp,
  kRender,
  kCalibrate,
  kOptics,
  kSim,
  kPlot,
  kConsole,
  kDevices,
  kSweep
};

struct CommandLine {
  Command command = Command::kDemo;  // no subcommand: the demo
  EstimateOptions estimate;
  VpOptions vp;
  RenderOptions render;
  CalibrateOptions calibrate;
  OpticsOptions optics;
  SimOptions sim;
  SweepOptions sweep;
  std::string plot_dir;
  ConsoleOptions console;
  double devices_watch_s = 0.0;
  std::string demo_out = "out/demo";
  // Set when the parse ends the run: 0 after --help (the text in `help`, for stdout), 2 on bad usage (one
  // line in `error`, for stderr, naming the option). Unset: run `command`.
  std::optional<int> exit_code;
  std::string help, error;
};

CommandLine parse_command_line(int argc, const char* const* argv);

// The fastest `aumer sim --speed` (and `sweep --speed`) any config allows: the motor board's largest wheel
// speed reference (protocol.h) on the largest wheel a config takes (vehicle.wheel_radius_m). The run's own
// limit, its config's top speed, is checked once the config is read (speed_above_top).
double largest_speed_option_mps();

// Options that take a number but lack the checked-number validator (a programming error; tests assert none).
std::vector<std::string> numeric_options_without_bounds();

}  // namespace aumer::app

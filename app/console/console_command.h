// `aumer console [--config FILE] [--log DIR] [--headless] [--script FILE] [--duration S] [--auto]
// [--clock real|sim]`: the operator console (a GLFW + Dear ImGui window) or, with --headless, the same engine
// without a window, in real time or on a simulated clock.
#pragma once

#include <string>

#include "app/config/config.h"
#include "app/console/console_controller.h"
#include "app/engine/robot.h"

namespace aumer::app {

struct ConsoleOptions {
  std::string config_path, log_dir, script_path;
  bool headless = false;
  bool start_auto = false;     // Start autonomous driving as soon as the pose is known
  int foxglove_port = 0;       // --foxglove PORT: the live view (0: off)
  double duration_s = 0.0;     // quit after this long (0: until SIGTERM/SIGINT or the window closes)
  std::string clock = "real";  // real | sim (headless only: simulated time, as fast as the computer allows)
};

int run_console(const ConsoleOptions& options);

// The windowed console: returns the exit code. Defined in console_window.cpp.
struct ConsoleSession {
  const AumerConfig& config;
  Robot& robot;
  EngineRunner& runner;
  ConsoleController& controller;
  const ConsoleOptions& options;
  hal::UsbWatcher& usb;
  std::string usb_status;           // "hot-plug", "polling" or why there is no USB
  std::string window_failure = {};  // why the window ended other than by a quit (the display went away)
};
int run_console_window(ConsoleSession& session);

// Set by SIGTERM/SIGINT: the console loops quit cleanly (robot stopped, log closed).
bool console_stop_requested();
// The same request from within (the display went away); async-signal-safe.
void request_console_stop();

}  // namespace aumer::app

// `aumer console`: wiring (config → devices → engine thread → session log) and the headless loop.
#include "app/console_command.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <thread>

#include "app/engine_runner.h"
#include "app/session_log.h"
#include "firmware/host/pty_firmware.h"

namespace aumer::app {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

DriveKey parse_key(const std::string& name) {
  if (name == "up") return DriveKey::kForward;
  if (name == "down") return DriveKey::kBackward;
  if (name == "left") return DriveKey::kLeft;
  return DriveKey::kRight;
}

// Runs the script's steps that are due; false once it says quit.
bool run_due_steps(const std::vector<ScriptStep>& steps, std::size_t& next, double elapsed_s,
                   std::uint64_t now_us, ConsoleController& controller, Robot& robot) {
  for (; next < steps.size() && steps[next].at_s <= elapsed_s; ++next) {
    const ScriptStep& s = steps[next];
    if (s.action == "key-down" || s.action == "key-up") {
      controller.key(parse_key(s.args[0]), s.action == "key-down", now_us);
    } else if (s.action == "focus-lost") {
      controller.focus_lost();
    } else if (s.action == "start") {
      std::string reason;
      if (!controller.start(reason))
        std::fprintf(stderr, "aumer console: Start refused: %s\n", reason.c_str());
    } else if (s.action == "stop") {
      controller.stop();
    } else if (s.action == "gains") {
      controller.set_gains(std::stoi(s.args[0]), std::stoi(s.args[1]));
    } else if (s.action == "motors") {
      controller.set_motors_enabled(s.args[0] == "on");
    } else if (s.action == "cut-link") {
      if (robot.sim) robot.sim->set_line_cut(s.args[0] == "on");
    } else if (s.action == "quit") {
      return false;
    }
  }
  return true;
}

}  // namespace

bool console_stop_requested() {
  return g_stop != 0;
}

int run_console(const ConsoleOptions& options) {
  const ConfigResult loaded = load_config(options.config_path);
  if (!loaded.config) {
    std::fprintf(stderr, "aumer console: %s\n", loaded.error.c_str());
    return 2;
  }
  const AumerConfig& config = *loaded.config;
  std::vector<ScriptStep> script;
  std::string error;
  if (!options.script_path.empty() && !parse_console_script(options.script_path, script, error)) {
    std::fprintf(stderr, "aumer console: %s\n", error.c_str());
    return 2;
  }
  if (!options.headless) {
    const char* display = std::getenv("DISPLAY");
    const char* wayland = std::getenv("WAYLAND_DISPLAY");
    if ((!display || !*display) && (!wayland || !*wayland)) {
      std::fprintf(
          stderr,
          "aumer console: no display (DISPLAY is not set); run it on a desktop or over remote desktop, "
          "or use --headless\n");
      return 1;
    }
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::signal(SIGPIPE, SIG_IGN);

  std::unique_ptr<Robot> robot = Robot::create(config, error);
  if (!robot) {
    std::fprintf(stderr, "aumer console: %s\n", error.c_str());
    return 1;
  }
  Engine engine(config, *robot->board, *robot->camera);
  if (!engine.open(firmware::monotonic_us(), error)) {
    std::fprintf(stderr, "aumer console: motor board: %s\n", error.c_str());
    return 1;
  }
  SessionLog log;
  if (!options.log_dir.empty() && !log.open(options.log_dir, error)) {
    std::fprintf(stderr, "aumer console: %s\n", error.c_str());
    return 2;
  }
  EngineRunner runner(engine, config.control.rate_hz, [&](const EngineSnapshot& s) {
    if (!options.log_dir.empty()) log.write(s);
  });
  runner.start();
  ConsoleController controller(runner, config.control);
  std::fprintf(stderr, "aumer console: motor board %s, camera %s%s\n",
               robot->sim ? ("simulated (firmware on " + robot->sim->device() + ")").c_str()
                          : config.motor_board.port.c_str(),
               robot->camera->describe().c_str(), options.headless ? ", headless" : "");

  hal::UsbWatcher usb;
  std::string usb_status = usb.open(error) ? (usb.hotplug() ? "USB hot-plug" : "USB polled") : error;
  if (!usb_status.empty() && usb_status.rfind("USB ", 0) != 0)
    std::fprintf(stderr, "aumer console: %s\n", usb_status.c_str());
  int code = 0;
  if (options.headless) {
    const std::uint64_t begin_us = firmware::monotonic_us();
    std::size_t next_step = 0;
    bool auto_pending = options.start_auto;
    while (!g_stop) {
      const std::uint64_t now_us = firmware::monotonic_us();
      const double elapsed_s = (now_us - begin_us) * 1e-6;
      if (!run_due_steps(script, next_step, elapsed_s, now_us, controller, *robot)) break;
      const EngineSnapshot now_state = runner.snapshot();
      if (auto_pending && now_state.pose_known && now_state.link == hal::LinkState::kUp) {
        std::string reason;
        auto_pending = false;
        if (!controller.start(reason))
          std::fprintf(stderr, "aumer console: Start refused: %s\n", reason.c_str());
      }
      for (const hal::UsbEvent& event : usb.poll(now_us))
        std::fprintf(stderr, "aumer console: %s\n", controller.usb_event(event, config).c_str());
      controller.update(now_us);
      if (options.duration_s > 0 && elapsed_s >= options.duration_s) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  } else {
    ConsoleSession session{config, *robot, runner, controller, options, usb, usb_status};
    code = run_console_window(session);
  }
  runner.stop();
  log.close();
  const EngineSnapshot s = engine.snapshot();
  std::printf(
      "{\"ok\": %s, \"steps\": %llu, \"missed_deadlines\": %llu, \"worst_step_ms\": %.3f, \"frames\": %llu, "
      "\"frames_ok\": %llu, \"mode\": \"%s\", \"y_m\": %.3f}\n",
      code == 0 ? "true" : "false", static_cast<unsigned long long>(s.steps),
      static_cast<unsigned long long>(runner.missed_deadlines()), s.worst_step_s * 1e3,
      static_cast<unsigned long long>(s.frames), static_cast<unsigned long long>(s.frames_ok),
      control::to_string(s.mode), s.pose.y_m);
  return code;
}

}  // namespace aumer::app

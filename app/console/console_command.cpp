// `aumer console`: wiring (config → devices → engine thread → session log) and the headless loop.
#include "app/console/console_command.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "app/engine/engine_runner.h"
#include "app/log/foxglove_server.h"
#include "app/log/json_text.h"
#include "app/log/session_log.h"
#include "app/version/version.h"
#include "firmware/host/pty_firmware.h"

namespace aumer::app {
namespace {

// Figures to the digits they mean (a CLI audit: "duration_s":8.719999999999999).
double round_to(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale + 0.0;  // + 0.0: a rounded −0.00001 reads 0.0, not "-0.0"
}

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
// What the script says the window system would report: keys held, the mouse drive control.
struct ScriptedInput {
  bool held[4] = {false, false, false, false};
  struct {
    bool down = false;
    double v_mps = 0.0, omega_radps = 0.0;
  } pointer;
  bool stopped = false;  // the script said stop: a pending --auto is cancelled, as Stop always wins
};

bool run_due_steps(const std::vector<ScriptStep>& steps, std::size_t& next, double elapsed_s,
                   std::uint64_t now_us, ConsoleController& controller, Robot& robot, ScriptedInput& input) {
  bool(&held)[4] = input.held;
  auto& pointer = input.pointer;
  for (; next < steps.size() && steps[next].at_s <= elapsed_s; ++next) {
    const ScriptStep& s = steps[next];
    if (s.action == "key-down" || s.action == "key-up") {
      // As a window system reports it: held from the press to the release, whatever repeats come between.
      held[static_cast<int>(parse_key(s.args[0]))] = s.action == "key-down";
      controller.key(parse_key(s.args[0]), s.action == "key-down", now_us);
    } else if (s.action == "pointer") {
      pointer = {s.args[2] == "down", std::stod(s.args[0]), std::stod(s.args[1])};
    } else if (s.action == "focus-lost") {
      // As the window: everything released, and the keys the script still holds drive again only once let
      // go and pressed again (the window ignores presses while unfocused and blocks keys held when the
      // focus returns). The script's repeats of a held key went on driving (operator tryout).
      if (controller.focus_lost()) controller.notice("window lost focus: manual driving released");
      controller.lease().block_until_released(held);
    } else if (s.action == "start") {
      controller.start();
    } else if (s.action == "stop") {
      controller.stop();
      input.stopped = true;
    } else if (s.action == "gains") {
      controller.set_gains(std::stoi(s.args[0]), std::stoi(s.args[1]));
    } else if (s.action == "motors") {
      controller.set_motors_enabled(s.args[0] == "on");
    } else if (s.action == "cut-link") {
      // Fault injection exists only in the simulated robot's line (integrator tryout: on a serial board the
      // step did nothing, without a word).
      if (robot.simulated())
        robot.set_line_cut(s.args[0] == "on");
      else
        controller.notice("script: cut-link " + s.args[0] +
                          " ignored: only a simulated motor board's line can be cut (motor_board.port is " +
                          robot.describe_board() + ")");
    } else if (s.action == "quit") {
      return false;
    }
  }
  return true;
}

// A session that could not start: the error on stderr and, for scripts that read the summary line, an
// "ok": false line naming it (tryout: a headless start-up failure printed nothing on stdout).
int start_failed(const std::string& error, int exit_code = 1) {
  std::fprintf(stderr, "aumer console: %s\n", error.c_str());
  nlohmann::ordered_json failure;
  failure["ok"] = false;
  failure["aumer"] = version();
  failure["error"] = error;
  std::printf("%s\n", json_text(failure).c_str());
  return exit_code;
}

// Where a device's fault is set: the key and the file, so the message says what to change.
std::string key_hint(const char* key, const ConsoleOptions& options) {
  return std::string(" (") + key + (options.config_path.empty() ? "" : " in " + options.config_path) + ")";
}

}  // namespace

bool console_stop_requested() {
  return g_stop != 0;
}

void request_console_stop() {
  g_stop = 1;
}

int run_console(const ConsoleOptions& options) {
  const ConfigResult loaded = load_config(options.config_path);
  if (!loaded.config) {
    std::fprintf(stderr, "aumer console: %s\n", loaded.error.c_str());
    return 2;
  }
  const AumerConfig& config = *loaded.config;
  // In the window the operator drives: a script or --auto there did nothing, without a word (operator
  // tryout), and a robot that starts by itself in a window is not what a window promises.
  if (!options.headless && (!options.script_path.empty() || options.start_auto)) {
    std::fprintf(stderr,
                 "aumer console: %s drives a headless session; add --headless (in the window, the "
                 "operator drives: F5 starts)\n",
                 !options.script_path.empty() ? "--script" : "--auto");
    return 2;
  }
  std::vector<ScriptStep> script;
  std::string error;
  if (!options.script_path.empty() && !parse_console_script(options.script_path, script, error)) {
    std::fprintf(stderr, "aumer console: %s\n", error.c_str());
    return 2;
  }
  const bool simulated_clock = options.clock == "sim";
  if (simulated_clock && !options.headless) {
    std::fprintf(stderr, "aumer console: --clock sim runs without a window; add --headless\n");
    return 2;
  }
  // A script without a quit would run for ever, as fast as it can (integrator tryout: "2 stop" ran 1083
  // simulated seconds a wall second at full load until killed).
  const bool script_quits =
      std::any_of(script.begin(), script.end(), [](const ScriptStep& s) { return s.action == "quit"; });
  if (simulated_clock && !(options.duration_s > 0) && !script_quits) {
    std::fprintf(stderr,
                 "aumer console: --clock sim runs as fast as it can; give --duration or a --script "
                 "that quits%s\n",
                 script.empty() ? "" : (" (" + options.script_path + " has no quit step)").c_str());
    return 2;
  }
  const ClockKind clock_kind = simulated_clock ? ClockKind::kSimulated : ClockKind::kMonotonic;
  // A camera and board no robot has together is a bad config (exit 2, naming the file), not a device failure.
  if (const std::string bad = device_combination_error(config, clock_kind); !bad.empty()) {
    std::fprintf(stderr, "aumer console: %s%s\n",
                 options.config_path.empty() ? "" : (options.config_path + ": ").c_str(), bad.c_str());
    return 2;
  }
  if (!options.headless) {
    const char* display = std::getenv("DISPLAY");
    const char* wayland = std::getenv("WAYLAND_DISPLAY");
    if ((!display || !*display) && (!wayland || !*wayland))
      return start_failed(
          "no display (DISPLAY is not set); run it on a desktop or over remote desktop, or use --headless");
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  // A hang-up (the terminal or the SSH session that started it went away) is a quit too: it killed the
  // console outright, and the board's watchdog had to stop the robot (integrator tryout). Under nohup it
  // stays ignored.
  struct sigaction hangup {};
  if (sigaction(SIGHUP, nullptr, &hangup) == 0 && hangup.sa_handler != SIG_IGN)
    std::signal(SIGHUP, on_signal);
  std::signal(SIGPIPE, SIG_IGN);

  std::unique_ptr<Robot> robot = Robot::create(config, clock_kind, error);
  if (!robot)
    return start_failed(error + (config.camera_source.source.kind == DeviceSource::Kind::kMcap
                                     ? key_hint("camera.source", options)
                                     : std::string()));
  MonotonicClock monotonic;
  SimulatedClock simulated(1000, [&](std::uint64_t t_us) { robot->lockstep->advance_to(t_us); });
  Clock& clock = simulated_clock ? static_cast<Clock&>(simulated) : monotonic;
  Engine engine(config, *robot->board, *robot->camera);
  // Headless, nobody would see a missing board: one error, no run. The window opens with the link lost and
  // the board tried every second, as for a missing camera (operator tryout: a missing port ended the console
  // before any window, while a missing camera opened it with CAMERA DOWN).
  if (!engine.open(clock.now_us(), error, !options.headless)) {
    std::string text = "motor board: " + error +
                       (config.motor_board.port.is_sim() ? "" : key_hint("motor_board.port", options));
    if (const std::string& camera = engine.snapshot().camera_fault; !camera.empty())
      text += "; " + camera + key_hint("camera.source", options);
    return start_failed(text);
  }
  for (const EngineEvent& event : engine.snapshot().events)
    std::fprintf(stderr, "aumer console: %s\n", event.text.c_str());
  if (!engine.snapshot().camera_fault.empty()) {
    // Headless, nobody would see a camera-down state: one error naming the source, no run without vision. The
    // window shows the state and the backend keeps retrying (a camera may be plugged in later).
    const std::string fault = engine.snapshot().camera_fault + key_hint("camera.source", options);
    if (options.headless) return start_failed(fault);
    std::fprintf(stderr, "aumer console: %s\n", fault.c_str());
  }
  const std::uint64_t opened_us = clock.now_us();
  // The live view's port first: a start that fails on it must not leave a --log folder holding a log, which
  // the retry would be refused (review).
  FoxgloveServer live;
  if (options.foxglove_port && !live.start(options.foxglove_port, config.live.open, error))
    return start_failed(error);
  struct {  // the session log's warnings, and which the engine took (below)
    std::mutex mutex;
    std::vector<std::string> texts;
    std::vector<bool> delivered;
  } log_warnings;
  SessionLog log;
  // A --log that cannot be written is a usage error (exit 2), with the summary line as every failed start
  // (researcher tryout: stdout was empty).
  if (!options.log_dir.empty() && !log.open(options.log_dir, error, SessionLogSettings::from(config)))
    return start_failed(error, 2);
  EngineRunner runner(engine, clock, config.control.rate_hz);
  std::unique_ptr<SessionLogThread> log_thread;
  if (!options.log_dir.empty()) {
    // The log's warnings (a disk filling, a write that failed) are the engine's events: the window's notice,
    // headless stderr, and the log itself while it can still be written. One the engine no longer took (the
    // log thread can be seconds behind a simulated clock's engine, and drains after it stopped) goes to
    // stderr at the end (review: it was lost).
    log.set_warning_handler([&runner, &log_warnings](const std::string& text) {
      std::size_t index;
      {
        std::lock_guard<std::mutex> lock(log_warnings.mutex);
        index = log_warnings.texts.size();
        log_warnings.texts.push_back(text);
        log_warnings.delivered.push_back(false);
      }
      runner.post([&log_warnings, index](Engine& e) {
        std::string said;
        {
          std::lock_guard<std::mutex> lock(log_warnings.mutex);
          log_warnings.delivered[index] = true;
          said = log_warnings.texts[index];
        }
        e.operator_notice(said);
      });
    });
    log_thread = std::make_unique<SessionLogThread>(log, /*drop_when_behind=*/!simulated_clock);
    runner.add_observer([&](const EngineSnapshot& s) { log_thread->push(s, robot->true_pose()); });
  }
  // The live view: the log's encoder on its own thread, dropping snapshots when more than 0.5 s behind (at
  // 100 Hz) rather than wait or let the view lag.
  SessionLog live_log;
  std::unique_ptr<SessionLogThread> live_thread;
  if (options.foxglove_port) {
    live_log.open_stream(live, SessionLogSettings::from(config));
    live_thread = std::make_unique<SessionLogThread>(live_log, /*drop_when_behind=*/true, /*capacity=*/50);
    runner.add_observer([&](const EngineSnapshot& s) { live_thread->push(s, robot->true_pose()); });
    std::fprintf(stderr, "aumer console: live view on ws://%s:%d (foxglove.websocket.v1)\n",
                 config.live.open ? "0.0.0.0" : "127.0.0.1", options.foxglove_port);
  }
  std::atomic<control::Mode> last_mode{control::Mode::kManual};  // before the shutdown's stop
  std::atomic<bool> ran_auto{false};  // in any step, whichever front end drove it (window or headless)
  runner.add_observer([&](const EngineSnapshot& s) {
    if (!s.shutting_down) last_mode = s.mode;
    if (s.mode == control::Mode::kAuto) ran_auto = true;
  });
  ConsoleController controller(runner, config.control);
  std::fprintf(stderr, "aumer console: motor board %s, camera %s%s\n", robot->describe_board().c_str(),
               robot->camera->describe().c_str(),
               options.headless ? (simulated_clock ? ", headless, simulated clock" : ", headless") : "");

  hal::UsbWatcher usb;
  std::string usb_status;
  if (!simulated_clock) {
    usb_status = usb.open(error) ? (usb.hotplug() ? "USB hot-plug" : "USB polled") : error;
    if (!usb_status.empty() && usb_status.rfind("USB ", 0) != 0)
      std::fprintf(stderr, "aumer console: %s\n", usb_status.c_str());
  }
  int code = 0;
  std::string window_failure;  // the window's own reason for ending (ConsoleSession::window_failure)
  std::uint64_t events_seen = 0;
  bool auto_posted = false;     // --auto's Start was given to the engine (which may have refused it)
  bool auto_cancelled = false;  // a Stop came before it could be
  if (options.headless) {
    const std::uint64_t begin_us = clock.now_us();
    std::size_t next_step = 0;
    ScriptedInput input;
    bool auto_pending = options.start_auto;
    // One operator tick: the script's due steps, --auto, USB events, the lease; false to quit.
    auto operator_tick = [&](std::uint64_t now_us) {
      if (g_stop) return false;
      const double elapsed_s = (now_us - begin_us) * 1e-6;
      if (!run_due_steps(script, next_step, elapsed_s, now_us, controller, *robot, input)) return false;
      // What the keyboard itself holds, as the window polls it: frees keys held through a Stop or a focus
      // change once the script lets them go.
      if (controller.lease().any_blocked()) controller.lease().keys_physically_down(input.held, now_us);
      controller.keys_held(input.held, now_us);
      controller.pointer(input.pointer.down, input.pointer.v_mps, input.pointer.omega_radps, now_us);
      const EngineSnapshot now_state = runner.snapshot();
      // A Stop before --auto could start cancels it (review: autonomous driving started after a script's
      // "0 stop", once the pose came).
      if (input.stopped) auto_pending = false;
      if (auto_pending && now_state.pose_known && now_state.link == hal::LinkState::kUp) {
        auto_pending = false;
        controller.start();
      }
      // Every event, as the window shows them (tryout: a link lost and back mid-session, headless, said
      // nothing; only refusals and stops were echoed).
      for (const EngineEvent& event : runner.events_since(events_seen))
        std::fprintf(stderr, "aumer console: %s\n", event.text.c_str());
      if (!simulated_clock)
        for (const hal::UsbEvent& event : usb.poll(now_us))
          std::fprintf(stderr, "aumer console: %s\n", controller.usb_event(event, config).c_str());
      controller.update(now_us);
      return !(options.duration_s > 0 && elapsed_s >= options.duration_s);
    };
    if (simulated_clock) {
      runner.run_until(operator_tick);  // the operator acts between steps, on the simulated clock
    } else {
      runner.start();
      while (operator_tick(clock.now_us()))
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      runner.stop();
    }
    // The shutdown's events too (integrator tryout: "shutting down: stopped, motors off" was only in the
    // MCAP, though headless every event goes to stderr).
    for (const EngineEvent& event : runner.events_since(events_seen))
      std::fprintf(stderr, "aumer console: %s\n", event.text.c_str());
    auto_posted = options.start_auto && !auto_pending && !input.stopped;
    auto_cancelled = options.start_auto && input.stopped;
  } else {
    runner.start();
    ConsoleSession session{config, *robot, runner, controller, options, usb, usb_status};
    code = run_console_window(session);
    runner.stop();
    window_failure = session.window_failure;
  }
  if (log_thread) log_thread->finish();
  {
    std::lock_guard<std::mutex> lock(log_warnings.mutex);
    for (std::size_t i = 0; i < log_warnings.texts.size(); ++i)
      if (!log_warnings.delivered[i])
        std::fprintf(stderr, "aumer console: %s\n", log_warnings.texts[i].c_str());
  }
  if (live_thread) live_thread->finish();
  live.stop();
  log.close();
  std::string failure;  // why the session is not "ok", for the summary line
  if (!window_failure.empty()) {
    failure = window_failure;
    if (code == 0) code = 1;
  }
  const std::string log_error = log.write_error();
  if (!log_error.empty()) {
    failure = "the session log is incomplete: " + log_error;
    std::fprintf(stderr, "aumer console: %s\n", failure.c_str());
    if (code == 0) code = 1;
  }
  const EngineSnapshot s = engine.snapshot();
  const bool camera_dead = s.frames == 0 && !s.camera_fault.empty();
  if (camera_dead) {
    // The key to change: camera.source, unless the fault names its own (a frame size names camera.width).
    const std::string dead =
        "no frame arrived: " + s.camera_fault +
        (s.camera_fault.find("camera.width") == std::string::npos ? key_hint("camera.source", options)
                                                                  : std::string());
    failure = failure.empty() ? dead : failure + "; " + dead;
    std::fprintf(stderr, "aumer console: %s\n", dead.c_str());
    if (code == 0) code = 1;
  }
  // Nor is a session that saw no frame although the camera never said why (operator tryout: a real-clock log
  // replayed on the simulated clock had every frame due hours later, and the summary said "ok"). Only once
  // frames were due: 2 s, or three periods of a slower camera.
  const double session_s = (s.now_us - opened_us) * 1e-6;
  const double frames_due_s = std::max(2.0, 3.0 / std::max(config.camera_source.rate_hz, 1e-3));
  if (s.frames == 0 && s.camera_fault.empty() && session_s >= frames_due_s) {
    char silent[96];
    std::snprintf(silent, sizeof silent, "no frame arrived in %.1f s from ", session_s);
    const std::string dead = silent + s.camera_name + key_hint("camera.source", options);
    failure = failure.empty() ? dead : failure + "; " + dead;
    std::fprintf(stderr, "aumer console: %s\n", dead.c_str());
    if (code == 0) code = 1;
  }
  // A board that never answered is no session (tryout: a port that was not the motor board gave "ok").
  // Only once the port had its chance: a session shorter than the first telemetry (66 ms) is no dead board
  // (review), and the simulated boards never fall silent.
  const bool board_silent = !s.board_answered && s.link == hal::LinkState::kSilent;
  if (board_silent) {
    const std::string never =
        "the motor board never answered" +
        (config.motor_board.port.is_sim() ? std::string() : key_hint("motor_board.port", options));
    std::fprintf(stderr, "aumer console: %s\n", never.c_str());
    // Beside a dead camera, not hidden by it (integrator tryout: the summary named only the camera).
    failure = failure.empty() ? never : failure + "; " + never;
    if (code == 0) code = 1;
  }
  // Wheels that turned under a zero command: a board that does not act on the host's commands is no session
  // (integrator tryout: 1 rad/s for 10 s, and "ok": true).
  if (s.wheels_uncommanded) {
    const std::string runaway = "the wheels turned with no command (the board did not act on the commands)";
    failure = failure.empty() ? runaway : failure + "; " + runaway;
    if (code == 0) code = 1;
  }
  // --auto that never started said nothing and ended "ok" (integrator tryout: 61 frames, none answered).
  // Named with its cause, and a failure once a pose had its chance (frames due, as above): the session did
  // not do what it was asked. Not where the camera or the board has been named already, nor after a Stop.
  if (options.headless && options.start_auto && !ran_auto.load() && !auto_cancelled && s.frames > 0 &&
      !board_silent) {
    std::string why;
    if (auto_posted) {
      if (!s.reason.empty()) why = "Start was refused: " + s.reason;  // else it began as the session ended
    } else if (!s.pose_known) {
      char counts[160];
      std::snprintf(counts, sizeof counts, "no pose: %llu frames, %llu answered, %llu taken by the filter",
                    static_cast<unsigned long long>(s.frames), static_cast<unsigned long long>(s.frames_ok),
                    static_cast<unsigned long long>(s.frames_taken));
      why = counts;
      if (s.estimate && !s.estimate->ok && !s.estimate->error.empty())
        why += " (the last: " + s.estimate->error + ")";
    } else {
      why = "the motor board's link was not up";
    }
    if (!why.empty()) {
      const bool had_its_chance = session_s >= frames_due_s;
      char ended[96];
      std::snprintf(ended, sizeof ended, "had not started when the session ended after %.2f s", session_s);
      const std::string never = std::string("--auto: autonomous driving ") +
                                (had_its_chance ? "never started" : ended) + ": " + why;
      std::fprintf(stderr, "aumer console: %s\n", never.c_str());
      if (had_its_chance) {
        failure = failure.empty() ? never : failure + "; " + never;
        if (code == 0) code = 1;
      }
    }
  }
  nlohmann::ordered_json summary;
  summary["ok"] = code == 0;
  if (code != 0 && !failure.empty()) summary["error"] = failure;
  summary["aumer"] = version();
  summary["steps"] = s.steps;
  summary["clock"] = simulated_clock ? "sim" : "real";
  summary["duration_s"] = round_to((s.now_us - opened_us) * 1e-6, 3);
  summary["missed_deadlines"] = runner.missed_deadlines();
  summary["worst_step_ms"] = round_to(s.worst_step_s * 1e3, 3);
  summary["longest_step_gap_ms"] = round_to(s.longest_step_gap_s * 1e3, 3);
  summary["stalls"] = s.stalls;
  summary["link_frames_received"] = s.link_stats.frames_received;
  summary["link_frames_malformed"] = s.link_stats.frames_malformed;  // from the board: dropped bytes
  summary["frames"] = s.frames;
  summary["frames_ok"] = s.frames_ok;
  summary["frames_taken"] = s.frames_taken;  // by the filter (frames_ok includes those its gate refused)
  summary["relocalisations"] = s.relocalisations;  // the filter restarted from frames that agreed
  summary["link_losses"] = s.link_losses;
  summary["board_answered"] = s.board_answered;  // a board that never answered lost no link
  summary["ran_auto"] = ran_auto.load();
  summary["mode"] = control::to_string(last_mode.load());
  summary["y_m"] = round_to(s.pose.y_m, 4);
  summary["final_cmd_v_mps"] = s.cmd_v_mps;  // after the shutdown's stop
  if (log_thread) summary["log_rows_dropped"] = log_thread->dropped();
  if (live_thread) summary["live_messages_dropped"] = live_thread->dropped() + live.dropped();
  if (robot->sim) summary["firmware_stalls"] = robot->sim->stalls();
  std::printf("%s\n", json_text(summary).c_str());
  return code;
}

}  // namespace aumer::app

// See console_controller.h.
#include "app/console/console_controller.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "app/cli/input_file.h"

namespace aumer::app {

ConsoleController::ConsoleController(EngineRunner& runner, const ControlConfig& control)
    : runner_(runner),
      lease_(control.drive_lease_s, control.manual_speed_mps, control.manual_radius_m),
      applied_{control.lateral_target_m, control.lookahead_m, control.tension_m} {}

void ConsoleController::text_focus(bool taken) {
  if (taken && !text_focus_) {
    lease_.block_held_keys();
    // Said when it stopped something (operator tryout: a click on a spinner with Up held stopped the robot,
    // and nothing said why).
    if (lease_.release_all())
      notice(
          "a text field took the keyboard: manual driving released (Enter or a click elsewhere gives the "
          "arrows back)");
  }
  if (!taken) told_typing_ = false;
  text_focus_ = taken;
}

void ConsoleController::drive_key_while_typing(DriveKey key) {
  bool pressed[4] = {false, false, false, false};
  pressed[static_cast<int>(key)] = true;
  lease_.block_until_released(pressed);
  if (told_typing_) return;
  told_typing_ = true;
  refuse(
      "a text field has the keyboard: the arrows do not drive (Enter or a click elsewhere gives them back; "
      "an arrow pressed meanwhile drives once let go and pressed again)");
}

void ConsoleController::start() {
  if (stop_held_) {
    refuse(
        "autonomous: Start refused: Stop is held (Esc, Space, the STOP button or the gamepad's B): "
        "let go of it first");
    return;
  }
  // The held drive inputs stay as they are: the engine refuses a Start while one is held (releasing them here
  // let autonomous driving start under an operator still holding Left).
  runner_.post([](Engine& e) {
    std::string reason;
    e.start_auto(reason);
  });
}

bool ConsoleController::focus_gained(const bool physically_down[4]) {
  static const char* const kNames[4] = {"Up", "Down", "Left", "Right"};
  const int blocked = lease_.block_until_released(physically_down);
  if (blocked < 0) return false;
  refuse(std::string("the ") + kNames[blocked] +
         " arrow was already held when the window got the focus: it drives once released and pressed again");
  return true;
}

void ConsoleController::stop(const std::string& reason) {
  // Stop wins over what is held, until it is let go; the operator is told why a held input does nothing.
  if (lease_.stop_latch()) refuse("stopped: what was held drives again only once let go and pressed again");
  runner_.post([reason](Engine& e) { e.stop_auto(reason); });
}

void ConsoleController::refuse(const std::string& text) {
  runner_.post([text](Engine& e) { e.operator_notice(text); });
}

bool ConsoleController::set_tuning(const TrackerTuning& tuning) {
  const TuningLimits& l = kTuningLimits;
  char text[160] = "";
  // Outside the live range (NaN too), unless it is a step back towards it from a value further out: the
  // config may set any value its schema allows (0.9 m), and a "−" from there (0.89 m) was refused, so the
  // operator could not bring it back (operator tryout).
  // (On the same side only: from 0.9 m, −0.8 m is less far out, but a 1.7 m step, wider than the range.)
  const auto off_by = [](double v, double lo, double hi) { return v < lo ? lo - v : v > hi ? v - hi : 0.0; };
  const auto refused = [&](double v, double current, double lo, double hi) {
    if (!(v == v)) return true;
    if (off_by(v, lo, hi) == 0) return false;
    const bool same_side = (v > hi && current > hi) || (v < lo && current < lo);
    return !(same_side && off_by(v, lo, hi) < off_by(current, lo, hi));
  };
  if (refused(tuning.lateral_target_m, applied_.lateral_target_m, -l.lateral_target_m, l.lateral_target_m))
    std::snprintf(text, sizeof text, "lateral target %.4g m refused: it must be from %.1f to %.1f m",
                  tuning.lateral_target_m, -l.lateral_target_m, l.lateral_target_m);
  else if (refused(tuning.lookahead_m, applied_.lookahead_m, l.lookahead_min_m, l.lookahead_max_m))
    std::snprintf(text, sizeof text, "look-ahead %.4g m refused: it must be from %.1f to %.1f m",
                  tuning.lookahead_m, l.lookahead_min_m, l.lookahead_max_m);
  else if (refused(tuning.tension_m, applied_.tension_m, l.tension_min_m, l.tension_max_m))
    std::snprintf(text, sizeof text,
                  "tension %.4g m refused: it must be from %.1f to %.1f m (below, the approach outruns the "
                  "loop and leaves the view)",
                  tuning.tension_m, l.tension_min_m, l.tension_max_m);
  if (text[0]) {
    refuse(text);
    return false;
  }
  applied_ = tuning;
  runner_.post([tuning](Engine& e) { e.set_tuning(tuning); });
  return true;
}

void ConsoleController::refuse_gains_text(double kc, double ki) {
  char text[160];
  std::snprintf(
      text, sizeof text,
      "gains Kc %g, Ki %g refused: each must be a whole number from 0 to 255 (the board's 8-bit gains)", kc,
      ki);
  refuse(text);
}

bool ConsoleController::set_gains(int kc, int ki) {
  if (kc < 0 || kc > 255 || ki < 0 || ki > 255) {
    refuse("gains Kc " + std::to_string(kc) + ", Ki " + std::to_string(ki) +
           " refused: each must be a whole number from 0 to 255 (the board's 8-bit gains)");
    return false;
  }
  if (kc == 0 && ki == 0) {
    // The loop's output is then always zero: every drive command reads as a blocked wheel (operator tryout:
    // "driving by hand, v +0.20" with the wheels at rest, and the wheel monitor blaming the encoders).
    refuse("gains Kc 0, Ki 0 refused: the speed loop's output would always be zero and nothing would drive");
    return false;
  }
  runner_.post([kc = std::uint8_t(kc), ki = std::uint8_t(ki)](Engine& e) { e.set_gains(kc, ki); });
  return true;
}

void ConsoleController::set_motors_enabled(bool on) {
  runner_.post([on](Engine& e) { e.set_motors_enabled(on); });
}

void ConsoleController::update(std::uint64_t now_us) {
  // Stop wins for as long as it is held, over drive inputs pressed under it too (operator tryout: Space or
  // the STOP button held down, Up pressed: the robot drove). What was pressed drives only once let go and
  // pressed again after the Stop, as what was held through a Stop.
  // Told only for an input pressed under the hold: what the Stop itself latched was told by stop() (review:
  // the gamepad's dead-man held through Esc read as pressed under it).
  if (stop_held_) {
    const int latched_before = lease_.latched_inputs();
    lease_.stop_latch();
    if (lease_.latched_inputs() > latched_before && !told_stop_held_) {
      told_stop_held_ = true;
      refuse(
          "Stop is held (Esc, Space, the STOP button or the gamepad's B): nothing drives; what was pressed "
          "under it drives again only once let go and pressed again");
    }
  } else {
    told_stop_held_ = false;
  }
  // Moving it now does not restart it (review: the notice said it would): only a new press does.
  if (lease_.take_pointer_held_still())
    refuse(
        "HOLD TO DRIVE stopped: held 3 s with the pointer still (a remote viewer that drops leaves the "
        "button down): let go and press again, and while holding it move the pointer now and then to drive "
        "on");
  const DriveLease::HoldCut cut = lease_.take_hold_cut();
  if (cut != DriveLease::HoldCut::kNone)
    refuse(cut == DriveLease::HoldCut::kOrphaned
               ? "manual driving stopped: an arrow held 1 s with no key event, as X repeats only the key "
                 "pressed last and that one was let go (a key-up lost looks the same): press the held arrow "
                 "again to drive on"
           : auto_repeat_ == 0
               ? "manual driving stopped: an arrow held 1 s with no key event, and the X server's keyboard "
                 "auto-repeat is off (x11vnc turns it off while a viewer is connected unless started with "
                 "-repeat; `xset r on` turns it back on), so a held arrow cannot be told from a lost key-up: "
                 "press it again, or drive with HOLD TO DRIVE"
               : "manual driving stopped: an arrow held 1 s with no key event (a key-up lost, or no "
                 "auto-repeat reaching the console): press it again to drive");
  ManualRequest request = lease_.request(now_us);
  if (text_focus_) {  // the arrows edit the field; a held gamepad is still held (not a release)
    const bool released = request.released;
    request = ManualRequest{};
    request.released = released;
  }
  runner_.post([request, now_us](Engine& e) {
    e.set_manual(request.active ? request.v_mps : 0.0, request.active ? request.omega_radps : 0.0, now_us,
                 request.released);
  });
}

namespace {
// /dev/serial/by-id/… and other links name the same node as the kernel's /dev/ttyUSB0.
std::string resolved(const std::string& path) {
  std::error_code ec;
  const auto canonical = std::filesystem::canonical(path, ec);
  return ec ? path : canonical.string();
}
}  // namespace

std::string ConsoleController::usb_event(const hal::UsbEvent& event, const AumerConfig& config) {
  const std::string& node = event.device.node;
  std::string text = std::string(event.arrived ? "arrived: " : "removed: ") + event.device.describe();
  if (event.arrived || node.empty()) return text;
  const DeviceSource& source = config.camera_source.source;
  std::string camera_node;
  if (source.kind == DeviceSource::Kind::kV4l2) {
    const std::string& device = source.target;
    camera_node =
        std::all_of(device.begin(), device.end(), ::isdigit) ? "/dev/video" + device : resolved(device);
  }
  const std::string board_node =
      config.motor_board.port.is_sim() ? "" : resolved(config.motor_board.port.target);
  if (node == camera_node || node == board_node) {
    const bool was_auto = runner_.snapshot().mode == control::Mode::kAuto;
    text = (node == camera_node ? "camera " : "motor board ") + node + " unplugged" +
           (was_auto ? ": autonomous driving stopped" : "");
    stop(text);
  }
  return text;
}

bool parse_console_script(const std::string& path, std::vector<ScriptStep>& steps, std::string& error) {
  std::string text;
  if (!read_input_file(path, kMaxTextFileBytes, text, error)) {
    error += " (the console script)";
    return false;
  }
  std::istringstream file(text);
  static const std::vector<std::pair<std::string, int>> kActions = {
      {"key-down", 1},     {"key-up", 1},     {"key-hold", 2}, {"key-hold-x", 2},
      {"pointer-hold", 3}, {"focus-lost", 0}, {"start", 0},    {"stop", 0},
      {"gains", 2},        {"motors", 1},     {"cut-link", 1}, {"quit", 0}};
  // Bounds: a script is a test or a demonstration, not a day's driving held key by key.
  constexpr double kMaxScriptTimeS = 86400;
  constexpr std::size_t kMaxExpandedSteps = 500000;  // about 4.6 hours of held keys
  std::size_t expanded = 0;
  std::string line;
  for (int number = 1; std::getline(file, line); ++number) {
    line = line.substr(0, line.find('#'));
    // Errors quote the line's words: none of its bytes reaches the terminal as a control, nor past ASCII (a
    // binary file's 0x9B is CSI to an 8-bit terminal; every word of a script is ASCII). Whitespace stays: it
    // separates the words.
    for (char& c : line)
      if ((static_cast<unsigned char>(c) < 0x20 && !std::isspace(static_cast<unsigned char>(c))) ||
          static_cast<unsigned char>(c) >= 0x7F)
        c = '?';
    std::istringstream words(line);
    ScriptStep step;
    std::string time_text;
    if (!(words >> time_text)) continue;
    const auto fail = [&](std::string what) {
      if (what.size() > 160) what = what.substr(0, 150) + "... (cut)";  // a quoted word is no page
      error = path + ":" + std::to_string(number) + ": " + what;
      return false;
    };
    try {
      std::size_t used = 0;
      step.at_s = std::stod(time_text, &used);
      if (used != time_text.size() || !std::isfinite(step.at_s) || step.at_s < 0)
        return fail("'" + time_text + "' is not a time in seconds");
      if (step.at_s > kMaxScriptTimeS) return fail("'" + time_text + "' is later than a day (86400 s)");
    } catch (const std::exception&) {
      return fail("'" + time_text + "' is not a time in seconds");
    }
    if (!(words >> step.action)) return fail("an action must follow the time");
    const auto known =
        std::find_if(kActions.begin(), kActions.end(), [&](const auto& a) { return a.first == step.action; });
    if (known == kActions.end()) return fail("unknown action '" + step.action + "'");
    for (std::string word; words >> word;)
      step.args.push_back(word);
    if (int(step.args.size()) != known->second)
      return fail("'" + step.action + "' takes " + std::to_string(known->second) + " argument(s)");
    if (step.action.rfind("key-", 0) == 0 && step.args[0] != "up" && step.args[0] != "down" &&
        step.args[0] != "left" && step.args[0] != "right")
      return fail("key must be up, down, left or right");
    if ((step.action == "motors" || step.action == "cut-link") && step.args[0] != "on" &&
        step.args[0] != "off")
      return fail("'" + step.action + "' takes on or off");
    if (step.action == "gains") {
      for (const std::string& gain : step.args) {
        const bool digits =
            !gain.empty() && gain.size() <= 3 &&
            std::all_of(gain.begin(), gain.end(), [](char c) { return c >= '0' && c <= '9'; });
        if (!digits || std::stoi(gain) > 255)
          return fail("gains takes two whole numbers from 0 to 255, not '" + gain + "'");
      }
    }
    const auto number_arg = [&](const std::string& word, double& value) {
      try {
        std::size_t used = 0;
        value = std::stod(word, &used);
        return used == word.size() && std::isfinite(value);
      } catch (const std::exception&) {
        return false;
      }
    };
    if (step.action == "key-hold" || step.action == "key-hold-x") {
      // Expanded here: the press, the auto-repeats, the release. key-hold repeats every 33 ms; key-hold-x as
      // an X server does by default (`xset q`: delay 660 ms, 25 repeats a second), with the key reported held
      // in between.
      double hold_s = 0;
      if (!number_arg(step.args[1], hold_s))
        return fail(step.action + " takes a key and a duration in seconds");
      if (!(hold_s > 0) || hold_s > 3600) return fail(step.action + " duration must be in (0, 3600] s");
      const std::string key = step.args[0];
      const bool x_default = step.action == "key-hold-x";
      // The window system reports the key held from the press to the release (the headless loop tracks it
      // from these steps, as the window polls it).
      // Bounded in total: a 1 kB script of hour-long holds expanded to 837 MB (CLI review).
      const double repeat_s = x_default ? 0.040 : 0.033;
      expanded += static_cast<std::size_t>(hold_s / repeat_s) + 2;
      if (expanded > kMaxExpandedSteps)
        return fail("the script's held keys add up to more than " + std::to_string(kMaxExpandedSteps) +
                    " key events (one every 33 ms while held): hold them for less in all");
      steps.push_back({step.at_s, "key-down", {key}});
      for (double t = x_default ? 0.660 : 0.033; t < hold_s; t += repeat_s)
        steps.push_back({step.at_s + t, "key-down", {key}});
      steps.push_back({step.at_s + hold_s, "key-up", {key}});
      continue;
    }
    if (step.action == "pointer-hold") {
      double v = 0, omega = 0, hold_s = 0;
      if (!number_arg(step.args[0], v) || !number_arg(step.args[1], omega) ||
          !number_arg(step.args[2], hold_s))
        return fail("pointer-hold takes a speed (m/s), a turn rate (rad/s) and a duration (s)");
      if (std::abs(v) > 1.0 || std::abs(omega) > 5.0 || !(hold_s > 0) || hold_s > 3600)
        return fail("pointer-hold: speed within ±1 m/s, turn rate within ±5 rad/s, duration in (0, 3600] s");
      steps.push_back({step.at_s, "pointer", {step.args[0], step.args[1], "down"}});
      steps.push_back({step.at_s + hold_s, "pointer", {"0", "0", "up"}});
      continue;
    }
    steps.push_back(step);
  }
  std::stable_sort(steps.begin(), steps.end(), [](const auto& a, const auto& b) { return a.at_s < b.at_s; });
  return true;
}

}  // namespace aumer::app

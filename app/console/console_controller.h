// The console's input logic without a window: operator events (keys, focus, buttons, gamepad, spinners)
// turned into engine requests through the drive lease. The GLFW window feeds it from its callbacks;
// `--headless
// --script` and the tests feed it from a script, so both exercise the same rules.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "app/console/drive_lease.h"
#include "app/engine/engine_runner.h"
#include "hal/usb_devices.h"

namespace aumer::app {

// What the operator may set live. Measured with the default camera (2 Hz, 0.5 s latency), `aumer sim
// --start-lateral A --lateral-target B --tension S --lookahead L`: the largest step this lateral range allows
// (1 m, from −0.5 to 0.5) peaks at 19.4° of heading at S = 1.0 m (16.4° at the default 1.524 m), inside the
// navigator's ±20° guard; below S = 1 m the approach is too quick for the loop's delays (0.6 m off the line:
// 24–31° at S = 0.1–0.5 m, for any L), so it leaves the view and stops. ±0.5 m keeps both runners in view and
// the robot 0.3 m clear of the simulated corridor's walls. The config file may set any value its schema
// allows.
struct TuningLimits {
  double lateral_target_m = 0.5;  // ±
  double lookahead_min_m = 0.2, lookahead_max_m = 5.0;
  double tension_min_m = 1.0, tension_max_m = 5.0;
};
inline constexpr TuningLimits kTuningLimits{};

class ConsoleController {
 public:
  ConsoleController(EngineRunner& runner, const ControlConfig& control);

  void key(DriveKey key, bool down, std::uint64_t now_us) { lease_.key(key, down, now_us); }
  // True when it released a drive input that was held.
  bool focus_lost() { return lease_.release_all(); }
  // The window got the focus with these arrows (Up, Down, Left, Right) held down already, pressed in another
  // window or before the focus went: they drive only once released and pressed again here (X's auto-repeat
  // would otherwise drive the robot from a press the console never saw). A notice says so; true if any.
  bool focus_gained(const bool physically_down[4]);
  // A text field has the keyboard: arrows edit it, they do not drive.
  void text_focus(bool taken);
  // An arrow pressed while a text field has the keyboard: a notice saying why nothing moves, once until no
  // field has it (an operator tryout pressed the arrows in a spinner and saw nothing happen, without a word).
  // The window reports a move straight from one field to the next (Tab) as text_focus(false) first.
  // The arrow drives only once let go and pressed again, as the notice says: held on after Enter, X's
  // auto-repeat drove it about a second later, the notice still on screen (operator tryout).
  void drive_key_while_typing(DriveKey key);
  void gamepad(const GamepadSample& sample, std::uint64_t now_us) { lease_.gamepad(sample, now_us); }
  // The arrows the window system reports held (polled every UI frame while focused).
  void keys_held(const bool held[4], std::uint64_t now_us) {
    if (!text_focus_) lease_.keys_held(held, now_us);
  }
  // The mouse-only drive control: held, with the speed and turn rate its sliders set.
  void pointer(bool held, double v_mps, double omega_radps, std::uint64_t now_us) {
    lease_.pointer(held, v_mps, omega_radps, now_us);
  }
  // The pointer moved while the control is held: its sign of life (DriveLease::pointer). A script's
  // pointer-hold never moves: it drives 3 s at most, as a mouse held still does.
  void pointer_moved(std::uint64_t now_us) { lease_.pointer_moved(now_us); }
  // Start is queued to the engine; whether it started, or why it was refused, comes back as an event. While a
  // Stop input is held (Esc, Space, the STOP button), Start is refused here: Stop wins for as long as it is
  // held (operator tryout: STOP held down with the mouse, F5 started autonomous driving under it), and no
  // drive input drives (update).
  void start();
  void stop_held(bool held) { stop_held_ = held; }
  void stop(const std::string& reason = "stopped by the operator");
  // A line for the operator, shown and logged as the engine's own events are.
  void notice(const std::string& text) { refuse(text); }
  // Applied only inside kTuningLimits / 0–255, or nearer them than the value in force and on its side (the
  // config may set one outside: the way back must be open, not a jump past the range); anything else is
  // refused with a notice naming the range, and nothing changes (never clamped into a value the operator did
  // not type). Returns whether it was sent.
  bool set_tuning(const TrackerTuning& tuning);
  bool set_gains(int kc, int ki);
  // Gains typed as numbers that are no whole numbers (12.5): refused with the same notice.
  void refuse_gains_text(double kc, double ki);
  void set_motors_enabled(bool on);
  DriveLease& lease() { return lease_; }
  // A USB arrival or removal: removing the configured camera or motor board stops autonomous driving.
  // Returns the line to show the operator.
  std::string usb_event(const hal::UsbEvent& event, const AumerConfig& config);

  // Once per UI frame (and at least every 100 ms): the lease's request to the engine.
  void update(std::uint64_t now_us);
  // The X server's keyboard auto-repeat: 1 on, 0 off, −1 not known (the window polls it): named in the
  // notice of a held arrow cut for want of key events.
  void keyboard_auto_repeat(int state) { auto_repeat_ = state; }

 private:
  void refuse(const std::string& text);  // a notice through the engine: shown and logged like its own
  EngineRunner& runner_;
  DriveLease lease_;
  TrackerTuning applied_;  // the tuning last sent (at first the config's)
  bool text_focus_ = false;
  bool stop_held_ = false;
  bool told_typing_ = false;     // the notice above was given for the present text focus
  bool told_stop_held_ = false;  // a drive input pressed under the present Stop hold was told why it is not
  int auto_repeat_ = -1;
};

// One line of a console script: "TIME_S ACTION [ARGS]" (# starts a comment). Actions: key-down KEY,
// key-up KEY (KEY: up down left right), key-hold KEY SECONDS (a press, X-style auto-repeat every 33 ms, then
// the release), key-hold-x KEY SECONDS (X's default auto-repeat: the first repeat after 660 ms, then 25 a
// second), pointer-hold V_MPS OMEGA_RADPS SECONDS (the mouse-only drive control held), focus-lost, start,
// stop, gains KC KI, motors on|off, cut-link on|off, quit.
struct ScriptStep {
  double at_s = 0.0;
  std::string action;
  std::vector<std::string> args;
};
// Parses a script; false with "FILE:LINE: problem" on the first bad line.
bool parse_console_script(const std::string& path, std::vector<ScriptStep>& steps, std::string& error);

}  // namespace aumer::app

// Manual driving as a lease (teleop practice: teleop_twist_joy's enable button, ROS cmd_vel timeouts): each
// input event renews it, and the robot stops on key-up, on focus loss, when a text field takes the keyboard,
// and when no event has come for `lease_s`. Remote-desktop clients send auto-repeat as press/release pairs
// (each pair nets out within a UI frame) and may lose a key-up on disconnect (the lease then runs out).
// Pure logic on the caller's clock, so the console's rules are tested without a window.
#pragma once

#include <cstdint>

namespace aumer::app {

enum class DriveKey { kForward, kBackward, kLeft, kRight };

struct GamepadSample {
  bool connected = false;
  bool enable_held = false;  // the dead-man button
  double forward = 0.0;      // −1 … 1 (stick up positive)
  double turn = 0.0;         // −1 … 1 (stick left positive: counter-clockwise)
};

struct ManualRequest {
  double v_mps = 0.0, omega_radps = 0.0;
  bool active = false;  // false: the lease is not held; command zero
  // Nothing held at all (no key down, the pointer drive and the gamepad's dead-man button up): a release, not
  // a lease that lapsed under a held input or a text field holding the keyboard (review: either read as a
  // release, and an input held through a fault drove once the fault ended).
  bool released = true;
};

class DriveLease {
 public:
  // `max_hold_s`: how long a key the window still reports held keeps driving without any key event (X starts
  // auto-repeat after 660 ms, so a real hold sends events well within a second; a key-up lost on a remote
  // desktop disconnect does not).
  DriveLease(double lease_s, double speed_mps, double radius_m, double max_hold_s = 1.0)
      : lease_us_(static_cast<std::uint64_t>(lease_s * 1e6)),
        max_hold_us_(static_cast<std::uint64_t>(max_hold_s * 1e6)),
        speed_mps_(speed_mps),
        radius_m_(radius_m) {}

  void set_speed(double speed_mps) { speed_mps_ = speed_mps; }
  void set_radius(double radius_m) { radius_m_ = radius_m; }
  double speed() const { return speed_mps_; }
  double radius() const { return radius_m_; }

  // A key press or an auto-repeat renews the lease; a release drops that key.
  void key(DriveKey key, bool down, std::uint64_t now_us);
  // Focus lost or a text field took the keyboard: everything released, the robot stops. True when a key or
  // the pointer drive was held. Not the gamepad: the console polls it whether or not the window has the
  // focus (its dead-man button is an explicit hold), so its drive resumes at the next poll.
  bool release_all();
  // Stop: as release_all, and every drive input held now stays ignored until it is released, so that a
  // held arrow's auto-repeat, the held pointer drive or the gamepad's held dead-man button cannot drive on
  // after a Stop (operator tryout: STOP clicked with Up held, the robot drove on). A key is freed as a key
  // held before the focus came is (keys_physically_down); the pointer and the gamepad when reported
  // released. True when something was held.
  bool stop_latch();
  // The keys held now are blocked as a Stop blocks them, freed once the keyboard shows them up (a text field
  // taking the keyboard: an arrow still down when it gives it back must not drive, review).
  void block_held_keys();
  // Keys (Up, Down, Left, Right) held down before this window could see their press: their events ignored,
  // auto-repeats and releases alike, until the keyboard's own state (keys_physically_down, polled) has shown
  // them up for 150 ms, longer than an auto-repeat's gap. Returns the first one blocked, or −1. (The window
  // system's key state cannot say: it never saw these presses.)
  int block_until_released(const bool physically_down[4]);
  void keys_physically_down(const bool down[4], std::uint64_t now_us);
  bool any_blocked() const { return blocked_[0] || blocked_[1] || blocked_[2] || blocked_[3]; }
  // How many drive inputs are held off (keys blocked, the pointer and the gamepad latched).
  int latched_inputs() const {
    return int(blocked_[0]) + int(blocked_[1]) + int(blocked_[2]) + int(blocked_[3]) + int(pointer_latched_) +
           int(pad_latched_);
  }
  // Polled every UI frame; renews the lease only while the dead-man button is held.
  void gamepad(const GamepadSample& sample, std::uint64_t now_us);
  // Polled every UI frame while the window has focus: which arrows the window system reports held. A key
  // pressed by an event and still held renews the lease between auto-repeat events (no dip before X's
  // auto-repeat starts), for at most `max_hold_s` after the last real event.
  void keys_held(const bool held[4], std::uint64_t now_us);
  // The mouse-only drive (the thesis' two sliders): while the operator holds the drive control down, the
  // robot drives at (v, ω); it stops on release and when the renewals stop, like a key. A held button sends
  // no events, so the press and the pointer's movement are its signs of life: held still for
  // kPointerStillLimitUs it stops and stays stopped until let go and pressed again (operator tryout: a VNC
  // viewer that dropped with the button down left x11vnc holding it, and the robot drove on for 13 s, until
  // the button was released by hand; a key's auto-repeat stops with the viewer, a held button does not).
  void pointer(bool held, double v_mps, double omega_radps, std::uint64_t now_us);
  // The pointer moved this UI frame (while the drive control is held: renews it).
  void pointer_moved(std::uint64_t now_us);
  // True once after the pointer drive stopped for being held still (for the notice).
  bool take_pointer_held_still();
  // Once, when an arrow the window still reports held stops driving for want of any key event for
  // max_hold_s (keys_held; the lease runs out lease_s after): a lost key-up, an X server with auto-repeat off
  // (x11vnc sets it while a viewer is connected: over VNC a held arrow drove 1.5 s and stopped without a
  // word, operator tryout), or an arrow held while another was pressed and let go (X repeats only the last
  // key pressed: kOrphaned, review).
  enum class HoldCut { kNone, kNoEvents, kOrphaned };
  HoldCut take_hold_cut();
  static constexpr std::uint64_t kPointerStillLimitUs = 3'000'000;

  ManualRequest request(std::uint64_t now_us) const;

 private:
  std::uint64_t lease_us_, max_hold_us_;
  double speed_mps_, radius_m_;
  bool held_[4] = {false, false, false, false};
  bool blocked_[4] = {false, false, false, false};      // see block_until_released
  bool pointer_latched_ = false, pad_latched_ = false;  // see stop_latch
  std::uint64_t up_since_us_[4] = {0, 0, 0, 0};         // + 1; 0: not seen up since blocked
  static constexpr std::uint64_t kUnblockAfterUpUs = 150000;
  std::uint64_t last_event_us_ = 0;    // the last press or auto-repeat
  std::uint64_t last_renewal_us_ = 0;  // … or the last poll that found a pressed key still held
  bool pointer_held_ = false;
  double pointer_v_mps_ = 0.0, pointer_omega_radps_ = 0.0;
  std::uint64_t pointer_us_ = 0;
  std::uint64_t pointer_alive_us_ = 0;  // the press, or the last movement while held
  bool pointer_held_still_ = false;     // see take_pointer_held_still
  HoldCut hold_cut_ = HoldCut::kNone;
  bool hold_cut_seen_ = false;  // said for the present hold
  int last_pressed_ = -1;       // the arrow pressed last (X auto-repeats it alone)
  GamepadSample pad_;
  bool pad_button_held_ = false;    // the last sample's dead-man button, whatever release_all did with pad_
  std::uint64_t held_seen_us_ = 0;  // the last time any drive input was seen held
  std::uint64_t pad_us_ = 0;
};

}  // namespace aumer::app

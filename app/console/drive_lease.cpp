// See drive_lease.h.
#include "app/console/drive_lease.h"

#include <cmath>
#include <utility>

namespace aumer::app {
namespace {
constexpr double kStickDeadzone = 0.12;
double deadzone(double v) {
  return std::abs(v) < kStickDeadzone ? 0.0 : v;
}
}  // namespace

void DriveLease::key(DriveKey key, bool down, std::uint64_t now_us) {
  const int k = static_cast<int>(key);
  // A blocked key's events are not trusted, its releases included: remote-desktop clients send auto-repeat
  // as release/press pairs (review), so only the keyboard's own state frees it (keys_physically_down).
  if (blocked_[k]) return;
  if (held_[k] || down) held_seen_us_ = now_us;  // held until now
  held_[k] = down;
  if (down) {
    last_event_us_ = last_renewal_us_ = now_us;
    hold_cut_seen_ = false;
    last_pressed_ = k;
  }
}

int DriveLease::block_until_released(const bool physically_down[4]) {
  int first = -1;
  for (int k = 0; k < 4; ++k) {
    if (!physically_down[k] || held_[k]) continue;
    blocked_[k] = true;
    up_since_us_[k] = 0;
    if (first < 0) first = k;
  }
  return first;
}

void DriveLease::keys_physically_down(const bool down[4], std::uint64_t now_us) {
  for (int k = 0; k < 4; ++k) {
    if (!blocked_[k]) continue;
    if (down[k]) {
      up_since_us_[k] = 0;
    } else if (up_since_us_[k] == 0) {
      up_since_us_[k] = now_us + 1;  // + 1: 0 means "not seen up"
    } else if (now_us + 1 - up_since_us_[k] >= kUnblockAfterUpUs) {
      blocked_[k] = false;
      up_since_us_[k] = 0;
    }
  }
}

void DriveLease::keys_held(const bool held[4], std::uint64_t now_us) {
  bool any = false;
  for (int k = 0; k < 4; ++k) {
    if (!held[k]) held_[k] = false;  // released without an event reaching us (e.g. while unfocused)
    any |= held_[k];
  }
  if (any) held_seen_us_ = now_us;
  if (any && last_event_us_ && now_us - last_event_us_ <= max_hold_us_) last_renewal_us_ = now_us;
  // Said when the lease runs out, not when its renewals stop (review: the notice said "stopped" half a
  // second before it was).
  if (any && last_event_us_ && now_us - last_event_us_ > max_hold_us_ &&
      now_us - last_renewal_us_ > lease_us_ && !hold_cut_seen_) {
    hold_cut_seen_ = true;
    hold_cut_ = last_pressed_ >= 0 && !held_[last_pressed_] ? HoldCut::kOrphaned : HoldCut::kNoEvents;
  }
}

DriveLease::HoldCut DriveLease::take_hold_cut() {
  return std::exchange(hold_cut_, HoldCut::kNone);
}

void DriveLease::pointer(bool held, double v_mps, double omega_radps, std::uint64_t now_us) {
  if (pointer_latched_) {  // held through a Stop: nothing until released
    if (!held) pointer_latched_ = false;
    return;
  }
  if (held || pointer_held_) held_seen_us_ = now_us;
  if (held && !pointer_held_) pointer_alive_us_ = now_us;  // the press
  if (held && now_us - pointer_alive_us_ > kPointerStillLimitUs) {
    // Held still too long: maybe nobody holds it (see the declaration). Stopped as by a Stop.
    pointer_held_ = false;
    pointer_us_ = 0;
    pointer_latched_ = true;
    pointer_held_still_ = true;
    return;
  }
  pointer_held_ = held;
  pointer_v_mps_ = v_mps;
  pointer_omega_radps_ = omega_radps;
  if (held) pointer_us_ = now_us;
}

void DriveLease::pointer_moved(std::uint64_t now_us) {
  if (pointer_held_) pointer_alive_us_ = now_us;
}

bool DriveLease::take_pointer_held_still() {
  const bool was = pointer_held_still_;
  pointer_held_still_ = false;
  return was;
}

void DriveLease::block_held_keys() {
  for (int k = 0; k < 4; ++k)
    if (held_[k]) {
      blocked_[k] = true;
      up_since_us_[k] = 0;
    }
}

bool DriveLease::stop_latch() {
  block_held_keys();
  // Kept if already latched: a second Stop must not free what the first holds (review: the pointer drive
  // and the gamepad drove again after a second Esc, as their latched input no longer read held).
  pointer_latched_ = pointer_latched_ || pointer_held_;
  pad_latched_ = pad_latched_ || (pad_.connected && pad_.enable_held);
  const bool was_held = release_all() || pad_latched_;
  return was_held;
}

bool DriveLease::release_all() {
  bool was_held = pointer_held_;
  // The pointer drive held through it drives again only once let go, as through a Stop: a press is its sign
  // of life (pointer), and a focus loss the script's pointer-hold went on holding through read as a new press
  // every time, restarting the 3 s limit (review). The window's button is released by a focus loss anyway.
  pointer_latched_ = pointer_latched_ || pointer_held_;
  for (bool& h : held_) {
    was_held |= h;
    h = false;
  }
  pad_ = {};
  last_event_us_ = last_renewal_us_ = 0;
  pad_us_ = 0;
  pointer_held_ = false;
  pointer_us_ = 0;
  return was_held;
}

void DriveLease::gamepad(const GamepadSample& sample, std::uint64_t now_us) {
  pad_button_held_ = sample.connected && sample.enable_held;
  if (pad_button_held_) held_seen_us_ = now_us;
  if (pad_latched_) {  // the dead-man button held through a Stop: nothing until it is let go
    if (!sample.connected || !sample.enable_held) pad_latched_ = false;
    pad_ = {};
    return;
  }
  pad_ = sample;
  if (sample.connected && sample.enable_held) pad_us_ = now_us;
}

ManualRequest DriveLease::request(std::uint64_t now_us) const {
  ManualRequest out;
  // … and for 150 ms: a remote desktop's auto-repeat comes as release/press pairs, and a pair split across
  // two UI frames must not read as a release (review).
  out.released = !(held_[0] || held_[1] || held_[2] || held_[3]) && !any_blocked() && !pointer_held_ &&
                 !pointer_latched_ && !pad_latched_ && !pad_button_held_ &&
                 now_us >= held_seen_us_ + kUnblockAfterUpUs;
  // The gamepad first: held dead-man button, sticks proportional.
  if (pad_.connected && pad_.enable_held && pad_us_ && now_us - pad_us_ <= lease_us_) {
    const double forward = deadzone(pad_.forward), turn = deadzone(pad_.turn);
    out.active = true;
    out.v_mps = forward * speed_mps_;
    // Turning at the set radius while moving; in place (at the speed over the radius) when not.
    out.omega_radps = turn * speed_mps_ / radius_m_;
    return out;
  }
  if (pointer_held_ && pointer_us_ && now_us - pointer_us_ <= lease_us_) {
    out.active = true;
    out.v_mps = pointer_v_mps_;
    out.omega_radps = pointer_omega_radps_;
    return out;
  }
  const bool fresh = last_renewal_us_ && now_us - last_renewal_us_ <= lease_us_;
  if (!fresh) return out;
  const int forward = int(held_[0]) - int(held_[1]);
  const int left = int(held_[2]) - int(held_[3]);
  if (forward == 0 && left == 0) return out;
  out.active = true;
  out.v_mps = forward * speed_mps_;
  // Reversing with Left still swings the nose left, as a steering wheel would not: keep ω's sign with the
  // key.
  out.omega_radps = left * speed_mps_ / radius_m_;
  return out;
}

}  // namespace aumer::app

// The window's input events, handed to Dear ImGui a frame at a time. ImGui 1.86 reads keys as state once a
// frame and takes typed characters before shortcuts, so events that arrive together between two frames (a
// quick tap, xdotool, a VNC client sending a burst) are misread: a press and its release never seen, or a
// digit typed right after Ctrl+A inserted before the selection was made and then replaced by the next
// (operator tryout: a gain typed as 41 applied as 1, 4 tries in 12). ImGui 1.87 fixed this in its own event
// queue ("input trickling"); this is that rule for 1.86: within one frame each key and the mouse buttons
// change at most once, typed text never shares a frame with a button change or with a change of a key ImGui
// reads as state (all but the printable keys, whose own press and release may come with their text: a
// frame a character), and a change of focus
// ends its frame (ImGui clears its keys at the next frame's start: a key after it belongs to the frame
// after). The mouse wheel goes through it too, and never shares a frame with a button change (review: a
// notch right after a press on STOP scrolled the panel under the press before ImGui saw it, and its release
// clicked Start). Pure logic; the window's own safety actions (Stop, Start, the drive lease) do not wait for
// it.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>

namespace aumer::app {

struct UiInputEvent {
  enum class Kind { kKey, kChar, kMouseButton, kFocus, kScroll };
  Kind kind = Kind::kKey;
  int code = 0;            // kKey: the GLFW key; kMouseButton: the button
  int scancode = 0;        // kKey only
  int action = 0;          // kKey, kMouseButton: GLFW_PRESS (1), GLFW_RELEASE (0), GLFW_REPEAT (2);
                           // kFocus: 1 gained, 0 lost
  int mods = 0;            // kKey, kMouseButton
  unsigned codepoint = 0;  // kChar only
  float x = 0, y = 0;      // kMouseButton, kScroll: the pointer at the event, window coordinates
  float dx = 0, dy = 0;    // kScroll: the wheel's offsets
  // kMouseButton: the window's own notes on the press (what it was on, how many Stops had come before it),
  // carried to its handing over.
  int tag = 0;
  std::uint64_t tag_serial = 0;
};

class InputTrickle {
 public:
  void push(const UiInputEvent& event) { queue_.push_back(event); }
  // Hands over, in order, the events this frame can take, and keeps the rest for the next frame.
  void feed_frame(const std::function<void(const UiInputEvent&)>& deliver);
  bool empty() const { return queue_.empty(); }
  std::size_t size() const { return queue_.size(); }

 private:
  std::deque<UiInputEvent> queue_;
};

}  // namespace aumer::app

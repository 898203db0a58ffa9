#include "app/console/input_trickle.h"

#include <set>

namespace aumer::app {

namespace {

// A key ImGui reads as held-down state while a text field has the keyboard: everything but the printable
// keys (GLFW_KEY_SPACE … GLFW_KEY_GRAVE_ACCENT, whose text comes as characters), and those too with Ctrl or
// Super (Ctrl+A, Ctrl+V). A printable key's press and release may share a frame with its character: typing
// then takes a frame a character, not two or three.
bool read_as_state(const UiInputEvent& event) {
  constexpr int kSpace = 32, kGraveAccent = 96, kModControl = 0x2, kModSuper = 0x8;
  const bool printable = event.code >= kSpace && event.code <= kGraveAccent;
  return !printable || (event.mods & (kModControl | kModSuper)) != 0;
}

}  // namespace

void InputTrickle::feed_frame(const std::function<void(const UiInputEvent&)>& deliver) {
  constexpr int kRepeat = 2;  // GLFW_REPEAT: no change of state (ImGui 1.86's backend ignores it)
  std::set<int> keys_changed;
  bool state_key_changed = false, button_changed = false, text_typed = false, scrolled = false;
  while (!queue_.empty()) {
    const UiInputEvent& event = queue_.front();
    switch (event.kind) {
      case UiInputEvent::Kind::kKey:
        if (event.action != kRepeat) {
          const bool state = read_as_state(event);
          if ((text_typed && state) || keys_changed.count(event.code)) return;
          keys_changed.insert(event.code);
          state_key_changed |= state;
        }
        break;
      case UiInputEvent::Kind::kMouseButton:
        if (text_typed || button_changed || scrolled) return;
        button_changed = true;
        break;
      case UiInputEvent::Kind::kScroll:
        if (button_changed)
          return;  // a notch after a press: the press is handed over on the layout it was made on
        scrolled = true;
        break;
      case UiInputEvent::Kind::kChar:
        if (state_key_changed || button_changed) return;
        text_typed = true;
        break;
      case UiInputEvent::Kind::kFocus:
        deliver(event);
        queue_.pop_front();
        return;
    }
    deliver(event);
    queue_.pop_front();
  }
}

}  // namespace aumer::app

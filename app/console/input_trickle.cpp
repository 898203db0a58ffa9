#include "app/console/input_trickle.h"

#include <set>

namespace aumer::app {

void InputTrickle::feed_frame(const std::function<void(const UiInputEvent&)>& deliver) {
  constexpr int kRepeat = 2;  // GLFW_REPEAT: no change of state (ImGui 1.86's backend ignores it)
  std::set<int> keys_changed;
  bool button_changed = false, text_typed = false;
  while (!queue_.empty()) {
    const UiInputEvent& event = queue_.front();
    switch (event.kind) {
      case UiInputEvent::Kind::kKey:
        if (event.action != kRepeat) {
          if (text_typed || keys_changed.count(event.code)) return;
          keys_changed.insert(event.code);
        }
        break;
      case UiInputEvent::Kind::kMouseButton:
        if (text_typed || button_changed) return;
        button_changed = true;
        break;
      case UiInputEvent::Kind::kChar:
        if (!keys_changed.empty() || button_changed) return;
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

// Which arrow keys are down on the keyboard now, asked of the window system itself. GLFW knows only the
// presses its window received: a key pressed in another window, or before the focus went, reads as up there.
#pragma once

struct GLFWwindow;

namespace aumer::app {

// down: Up, Down, Left, Right. False (down untouched) where the platform cannot say (not X11).
bool arrows_physically_down(GLFWwindow* window, bool down[4]);

}  // namespace aumer::app

// Which arrow keys are down on the keyboard now, asked of the window system itself. GLFW knows only the
// presses its window received: a key pressed in another window, or before the focus went, reads as up there.
#pragma once

struct GLFWwindow;

namespace aumer::app {

// down: Up, Down, Left, Right. False (down untouched) where the platform cannot say (not X11).
bool arrows_physically_down(GLFWwindow* window, bool down[4]);

// The X server's global keyboard auto-repeat (XGetKeyboardControl): 1 on, 0 off, −1 not known (not X11).
int keyboard_auto_repeat();

// The X server going away (Xvfb stopped, the VNC or xrdp session ended, the SSH tunnel closed): Xlib's
// default is exit(1) from inside the call that noticed, with the engine still driving, the logs cut mid-row
// and, as the log thread met the static destructors, a segfault (operator tryout). Watched, the display is
// marked dead instead (Xlib's calls on it return), `quit` is called (it must be async-safe: it sets the
// console's stop request), and the window's loop ends as for SIGTERM: the robot stopped, the logs closed.
// False where there is no X display (nothing watched).
bool watch_display_loss(void (*quit)());
bool display_lost();

}  // namespace aumer::app

// See physical_keys.h. X11 only (Debian's GLFW is its X11 build; Xvfb, x11vnc and xrdp are X servers): the
// keymap the server holds (XQueryKeymap). Kept out of the window's file: Xlib's macros (None, Status, Bool)
// collide with other headers.
#include "app/console/physical_keys.h"

#include <GLFW/glfw3.h>
#include <X11/Xlib.h>
#include <X11/keysym.h>

// GLFW's native-access function (glfw3native.h declares it, but with GLFW_EXPOSE_NATIVE_X11 that header also
// wants Xrandr's, which nothing here uses).
extern "C" Display* glfwGetX11Display(void);

#include <atomic>
#include <cstdio>

namespace aumer::app {
namespace {

std::atomic<bool> g_display_lost{false};
void (*g_quit)() = nullptr;

int on_io_error(Display*) {
  if (!g_display_lost.exchange(true))
    std::fprintf(stderr,
                 "aumer console: the connection to the X display was lost: quitting as for SIGTERM\n");
  if (g_quit) g_quit();
  return 0;  // then the exit handler below, not exit(1)
}

// Returning marks the display dead: Xlib's calls on it return at once from now on (libX11 1.7 and later).
void on_io_error_exit(Display*, void*) {}

}  // namespace

// Xlib's I/O error handler is the process's, not the display's: the console's window is the one display it
// opens, on the main thread.
bool watch_display_loss(void (*quit)()) {
  Display* display = glfwGetX11Display();
  if (!display) return false;
  g_quit = quit;
  XSetIOErrorHandler(on_io_error);
  XSetIOErrorExitHandler(display, on_io_error_exit, nullptr);
  return true;
}

bool display_lost() {
  return g_display_lost.load();
}

bool arrows_physically_down(GLFWwindow*, bool down[4]) {
  Display* display = glfwGetX11Display();
  if (!display || g_display_lost.load()) return false;  // a dead display's replies are never filled
  char keys[32];
  XQueryKeymap(display, keys);
  const KeySym syms[4] = {XK_Up, XK_Down, XK_Left, XK_Right};
  for (int k = 0; k < 4; ++k) {
    const KeyCode code = XKeysymToKeycode(display, syms[k]);
    down[k] = code != 0 && (keys[code / 8] & (1 << (code % 8))) != 0;
  }
  return true;
}

int keyboard_auto_repeat() {
  Display* display = glfwGetX11Display();
  if (!display || g_display_lost.load()) return -1;
  XKeyboardState state;
  XGetKeyboardControl(display, &state);
  return state.global_auto_repeat == AutoRepeatModeOn ? 1 : 0;
}

}  // namespace aumer::app

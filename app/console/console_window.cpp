// The operator console window (thesis §3.3.4, Fig. 3.4, listing C.2): GLFW + Dear ImGui with the OpenGL3
// backend. One dashboard, every area visible at 1280×800 and readable at 1024×768: video with overlays, map,
// manual driving, autonomous Start/Stop, pose-tracking and motor-controller spinners, power, plots and a
// status bar. It redraws at most 30 times a second while something moves and a few times a second when idle,
// so a software renderer (llvmpipe under VNC or xrdp) keeps up; it never waits on a device — the engine
// thread does.
#define GL_SILENCE_DEPRECATION
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>
#include <imgui_internal.h>  // ImGuiContext: which item has the keyboard now (io.WantTextInput lags a frame)

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "app/console/console_command.h"
#include "app/console/console_window.h"
#include "app/console/input_trickle.h"
#include "app/console/overlay.h"
#include "app/console/physical_keys.h"
#include "firmware/host/pty_firmware.h"

namespace aumer::app {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kHistoryS = 60.0;

// A tooltip wrapped at 40 em: one long line ran past the window's edge (operator tryout).
void wrapped_tooltip(const std::string& text) {
  ImGui::BeginTooltip();
  ImGui::PushTextWrapPos(ImGui::GetFontSize() * 40.0f);
  ImGui::TextUnformatted(text.c_str());
  ImGui::PopTextWrapPos();
  ImGui::EndTooltip();
}

// A minute of one signal, for the plots.
// A gap in the data (wheel speeds while the link is down, the battery unknown) is a NaN sample: the plot
// breaks its line there rather than join the ends (operator tryout), and no pause in the window's own
// sampling reads as one (review).
struct Series {
  std::deque<std::pair<double, float>> samples;
  void add(double t_s, double value) {
    if (!std::isfinite(value)) return;
    push(t_s, static_cast<float>(value));
  }
  void gap(double t_s) {
    if (!samples.empty() && !std::isnan(samples.back().second)) push(t_s, NAN);
  }
  // The last real sample, or null.
  const std::pair<double, float>* last() const {
    for (auto it = samples.rbegin(); it != samples.rend(); ++it)
      if (!std::isnan(it->second)) return &*it;
    return nullptr;
  }

 private:
  void push(double t_s, float value) {
    samples.emplace_back(t_s, value);
    while (!samples.empty() && samples.front().first < t_s - kHistoryS)
      samples.pop_front();
  }
};

struct MapView {
  double metres_per_px = 0.01;
  double centre_x_m = 0.0, centre_y_m = 0.0;
  bool follow = true;
};

// The window's own state between frames.
struct ConsoleUi {
  GLuint video_texture = 0;
  int texture_w = 0, texture_h = 0;
  std::uint64_t shown_frame = ~0ull;
  bool shown_stale = false;  // the frame shown was drawn dimmed
  MapView map;
  std::deque<ImVec2> trail_estimate, trail_true;  // world metres
  Series heading_deg, lateral_error_m, sigma_x_m, left_radps, right_radps, battery_v;
  double last_sample_s = -1;
  TrackerTuning tuning;
  int kc = 8, ki = 5;
  bool motors = true;
  std::string notice;      // the last engine event or window message (Start refused, focus lost, …)
  double notice_t_s = -1;  // engine time it happened
  std::uint64_t events_seen = 0;
  ImVec2 cursor_world{NAN, NAN};
  ImGuiID text_field = 0;                   // the text field that had the keyboard at the last check
  std::uint64_t auto_repeat_polled_us = 0;  // when the X server's keyboard auto-repeat was last asked
  // The mouse-only drive (thesis listing C.2's two sliders): speed with reverse, and steering, as the turn to
  // the right (omega_from_turn_right_radps: the slider's right is a right turn).
  float drive_v_mps = 0.2f, drive_turn_right_radps = 0.0f;
  float power_block_px = 70;  // the Power section's height at the last frame (the notice's room ends there)
  // The Controls panel's STOP, and its battery bar, wholly in view (else the status bar has them).
  bool stop_in_view = true, battery_in_view = true;
  bool notice_in_view = true;  // the notice's first line (else the status bar has it, cut to its room)
  std::optional<ImVec4> stop_drawn_before;  // the panel's STOP as the frame before drew it (stop_button)
  // Screen rectangles of the widgets a test clicks (AUMER_CONSOLE_LAYOUT=FILE writes them as JSON).
  std::map<std::string, ImVec4> layout;
};

// A slider whose value, dragged, applies at once, and typed after Ctrl+click applies as the field is left
// (Enter, or a click elsewhere), as the spinners' typed values do: ImGui parses the text at every keystroke,
// so "0.05" passed 0 on its way, and a Stop (Space, Esc) in the middle, which discards the field, left the
// speed at +0.00 (operator tryout). Clamped to the range, as dragging is.
void slider_typed_on_enter(const char* label, float* value, float lo, float hi, const char* format) {
  float edited = *value;
  ImGui::SliderFloat(label, &edited, lo, hi, format, ImGuiSliderFlags_AlwaysClamp);
  if (!ImGui::TempInputIsActive(ImGui::GetItemID())) *value = edited;
}

// Remembers where the last item was drawn, for AUMER_CONSOLE_LAYOUT.
void mark(ConsoleUi& ui, const char* name) {
  const ImVec2 lo = ImGui::GetItemRectMin(), hi = ImGui::GetItemRectMax();
  ui.layout[name] = ImVec4(lo.x, lo.y, hi.x - lo.x, hi.y - lo.y);
}
// The part of the last item in view (clipped to its window) as (x, y, width, height); none when no part is.
std::optional<ImVec4> shown_item_rect() {
  ImRect shown(ImGui::GetItemRectMin(), ImGui::GetItemRectMax());
  shown.ClipWithFull(ImGui::GetCurrentWindow()->InnerClipRect);
  if (!(shown.GetWidth() > 0 && shown.GetHeight() > 0)) return std::nullopt;
  return ImVec4(shown.Min.x, shown.Min.y, shown.GetWidth(), shown.GetHeight());
}
bool same_rect(const ImVec4& a, const ImVec4& b) {
  return a.x == b.x && a.y == b.y && a.z == b.z && a.w == b.w;
}
// Where each button marked with mark_shown was drawn, and since when it has been drawn just there.
std::map<std::string, std::pair<ImVec4, std::uint64_t>, std::less<>> g_shown_since;
// The part of the last item in view, or no entry when none is: a press is hit-tested against it
// (press_target), and a button scrolled away is not there to press. Whether it moved (or came into view) at
// this frame.
bool mark_shown(ConsoleUi& ui, const char* name) {
  const std::optional<ImVec4> r = shown_item_rect();
  if (!r) {
    ui.layout.erase(name);
    g_shown_since.erase(name);
    return false;
  }
  ui.layout[name] = *r;
  if (const auto seen = g_shown_since.find(name);
      seen != g_shown_since.end() && same_rect(seen->second.first, *r))
    return false;
  g_shown_since[name] = {*r, firmware::monotonic_us()};
  return true;
}

void write_layout(const ConsoleUi& ui, const char* path) {
  const std::string temporary = std::string(path) + ".tmp";
  {
    std::ofstream out(temporary);
    out << "{";
    const char* comma = "";
    for (const auto& [name, r] : ui.layout) {
      out << comma << "\"" << name << "\": [" << r.x << ", " << r.y << ", " << r.z << ", " << r.w << "]";
      comma = ", ";
    }
    out << "}\n";
  }
  std::rename(temporary.c_str(), path);  // a reader never sees half a file
}

// Wrapped text of at most `max_lines` lines at the current width, cut with "..." and whole in a tooltip: a
// long notice (a camera path, a refused Start's reason) wrapped to six lines and pushed the Power section
// (the battery bar) out of the panel (operator tryout).
void text_wrapped_at_most(const std::string& text, int max_lines) {
  const float width = ImGui::GetContentRegionAvail().x;
  const float max_height = ImGui::GetTextLineHeight() * float(max_lines) + 1.0f;
  auto height = [&](const std::string& t) { return ImGui::CalcTextSize(t.c_str(), nullptr, false, width).y; };
  if (height(text) <= max_height) {
    ImGui::TextWrapped("%s", text.c_str());
    return;
  }
  std::size_t lo = 0, hi = text.size();  // the longest prefix that, with "...", fits
  while (lo < hi) {
    const std::size_t mid = (lo + hi + 1) / 2;
    if (height(text.substr(0, mid) + "...") <= max_height)
      lo = mid;
    else
      hi = mid - 1;
  }
  while (lo > 0 && (static_cast<unsigned char>(text[lo]) & 0xC0) == 0x80)
    --lo;  // not inside a UTF-8 "°"
  ImGui::TextWrapped("%s...", text.substr(0, lo).c_str());
  if (ImGui::IsItemHovered()) wrapped_tooltip(text);
}

// Two readouts on one line when they fit the width left, else one under the other: at 800 px the line was cut
// through its unit ("omega +0.00", operator tryout).
void text_pair(const std::string& first, const std::string& second) {
  const std::string both = first + "  " + second;
  if (ImGui::CalcTextSize(both.c_str()).x <= ImGui::GetContentRegionAvail().x) {
    ImGui::TextUnformatted(both.c_str());
  } else {
    ImGui::TextUnformatted(first.c_str());
    ImGui::TextUnformatted(second.c_str());
  }
}

// Whether a spinner's label fits beside it in the width left; a group of spinners asks for its longest label,
// so that their labels stand all beside or all above (800 px: "lateral ta", "look-aheac", operator tryout).
bool label_fits_beside(const char* longest_label) {
  return ImGui::CalcItemWidth() + ImGui::GetStyle().ItemInnerSpacing.x +
             ImGui::CalcTextSize(longest_label).x <=
         ImGui::GetContentRegionAvail().x;
}

// A spinner with its label beside it, or above it. The field's id stays its label's.
bool input_double(const char* label, bool beside, double* value, double step, double step_fast,
                  const char* format, ImGuiInputTextFlags flags) {
  if (beside) return ImGui::InputDouble(label, value, step, step_fast, format, flags);
  ImGui::TextUnformatted(label);
  ImGui::PushID(label);
  const bool entered = ImGui::InputDouble("##field", value, step, step_fast, format, flags);
  ImGui::PopID();
  return entered;
}

// Wrapped, in a colour: a status line that would run past the column's edge at 800 px.
void text_wrapped_coloured(const ImVec4& colour, const std::string& text) {
  ImGui::PushStyleColor(ImGuiCol_Text, colour);
  ImGui::TextWrapped("%s", text.c_str());
  ImGui::PopStyleColor();
}

// A titled divider between control groups (ImGui 1.86 has no SeparatorText).
void section(const char* title) {
  ImGui::Spacing();
  ImGui::TextColored(ImVec4(0.55f, 0.75f, 1.0f, 1), "%s", title);
  ImGui::Separator();
}

ConsoleSession* g_session = nullptr;
ConsoleUi* g_ui = nullptr;

std::uint64_t now_us() {
  return firmware::monotonic_us();
}

// GLFW key events → the drive lease at once; ImGui sees them, with the typed text and the mouse buttons,
// a frame at a time (input_trickle.h: a quick tap's press and release, or a digit typed right after Ctrl+A,
// were misread when they came between two frames).
InputTrickle g_trickle;
// A Stop (Esc, Space) drops what a text field was being typed into: with Space, the typed value stayed in the
// field, still focused, and a later Enter applied it (operator tryout). Done at the next frame's start.
bool g_drop_text_field = false;

// ImGui 1.86's GLFW backend takes a press as "held this frame" at the pointer's position at the frame's
// start, not at the press: a press handed over late would land wherever the pointer is by then (review: a
// click on STOP behind typed text, the pointer then moved onto Start, restarted the robot). Its frame gets
// the position of the press (after ImGui_ImplGlfw_NewFrame), and a wheel notch's frame the notch's (one
// handed over behind typing zoomed wherever the pointer had gone, or nothing: mouse tryout).
std::optional<ImVec2> g_press_position;
// Where the left button was let go, in order, as the window's events had the pointer (on_mouse_button): ImGui
// takes a release at the first frame it sees the button up, which behind typed text is seconds later, and
// read it where the pointer had gone by then (review: a click on Start, the pointer moved off after it, was
// lost; pressed on Start, slid off, let go there and brought back, it started). That frame gets the
// release's own position.
std::deque<ImVec2> g_left_release_positions;
bool g_imgui_left_down = false;  // the left button as ImGui had it at the last frame

// The mouse buttons as the trickle has handed them to ImGui: ImGui 1.86's backend reads each button live
// (glfwGetMouseButton) at every frame, so a press still queued behind typed text was seen a frame early, at
// wherever the pointer was by then, and again when handed over (review: one click on STOP stopped twice, and
// a press on STOP slid onto Start clicked Start). Each frame a button is down for ImGui only when its press
// has been handed over and it is still down (a release is never held back).
bool g_button_handed_down[ImGuiMouseButton_COUNT] = {}, g_button_handed_press[ImGuiMouseButton_COUNT] = {};
// The pointer as the window's events have moved it, in their order: a press is hit-tested where it was made,
// not where the pointer is when its callback runs (review: with the pointer moved on within the same poll,
// a press on STOP was taken on Start, 2 tries in 5).
double g_pointer_x = NAN, g_pointer_y = NAN;

// What a press of the left button was on as the window showed it when the press was made (on_mouse_button's
// hit test of the last frame drawn, the one on screen), carried with the press through the trickle: ImGui may
// take the press on a later layout (a wheel notch or a resize handed over first), so its click on Start, and
// its hold on HOLD TO DRIVE, count only when the press was made on that button as shown, and shown there
// for kMovedGraceUs at least (review: with typed text queued, a press on plain text 0.35 s after a notch
// started autonomous driving; a second click elsewhere turned a STOP press's click into a Start; a notch
// handed over just before a press put Start under it).
enum PressTarget : int { kPressOnOther = 0, kPressOnStop, kPressOnStart, kPressOnHoldToDrive, kPressOnMoved };
// The target of the left press ImGui was handed last: the one whose click or hold it is processing (none
// once its release has been processed: end_stop_buttons_frame).
int g_handed_left_press_target = kPressOnOther;
// The operator's Stops in the window (Esc, Space, a STOP, the gamepad's B), counted as they come, and the
// count when the press ImGui was handed last was made: a click on Start, or a hold on HOLD TO DRIVE, whose
// press came before a Stop is no Start and no drive (review: behind typed text, Start clicked and then Esc,
// or STOP, 0.3 s later stopped, and the Start's late click started autonomous driving again; a hold pressed
// before Esc drove after it).
std::uint64_t g_operator_stops = 0, g_handed_left_press_stops = 0;
bool stopped_since_handed_press() {
  return g_operator_stops != g_handed_left_press_stops;
}
// Whether the press ImGui was handed last has had its "HOLD TO DRIVE not taken" said, or has driven (a Stop
// during a hold that drove is the controller's to say: "let go and press again", once).
bool g_said_hold_not_taken = false;
void operator_stop(ConsoleController& c) {
  ++g_operator_stops;
  c.stop();
}

void feed_imgui(GLFWwindow* window) {
  g_trickle.feed_frame([window](const UiInputEvent& e) {
    if (e.kind == UiInputEvent::Kind::kMouseButton) {
      const bool press = e.action == GLFW_PRESS;
      if (press) g_press_position = ImVec2(e.x, e.y);
      if (press && e.code == GLFW_MOUSE_BUTTON_LEFT) {
        g_handed_left_press_target = e.tag;
        g_handed_left_press_stops = e.tag_serial;
        g_said_hold_not_taken = false;
      }
      if (e.code >= 0 && e.code < ImGuiMouseButton_COUNT) {
        g_button_handed_down[e.code] = press;
        g_button_handed_press[e.code] |= press;
      }
    }
    switch (e.kind) {
      case UiInputEvent::Kind::kScroll:
        g_press_position = ImVec2(e.x, e.y);
        ImGui_ImplGlfw_ScrollCallback(window, e.dx, e.dy);
        break;
      case UiInputEvent::Kind::kKey:
        ImGui_ImplGlfw_KeyCallback(window, e.code, e.scancode, e.action, e.mods);
        break;
      case UiInputEvent::Kind::kChar:
        ImGui_ImplGlfw_CharCallback(window, e.codepoint);
        break;
      case UiInputEvent::Kind::kMouseButton:
        ImGui_ImplGlfw_MouseButtonCallback(window, e.code, e.action, e.mods);
        break;
      case UiInputEvent::Kind::kFocus:
        ImGui_ImplGlfw_WindowFocusCallback(window, e.action);
        break;
    }
  });
}

// Whether a text field has the keyboard as of the last frame drawn. Not io.WantTextInput: that is the value
// of the frame before, so for two frames after Enter (half a second when idle) an arrow was still taken for
// the field's, swallowed with a notice saying a field had the keyboard (an operator tryout).
ImGuiID text_field_with_keyboard() {  // 0: none
  const ImGuiContext& g = *ImGui::GetCurrentContext();
  return g.ActiveId != 0 && g.InputTextState.ID == g.ActiveId ? g.ActiveId : 0;
}
bool text_field_has_keyboard() {
  return text_field_with_keyboard() != 0;
}

// Input wakes the window, and the frames right after it come at 30 Hz even when idle: a click or Enter takes
// effect in the frame that sees it, which must not wait for the 250 ms idle redraw.
std::uint64_t g_last_input_us = 0;

// The Stop inputs held down now (Esc, Space, the STOP button): Start is refused while any is (Stop wins for
// as long as it is held, operator tryout), told to the controller as they change.
bool g_stop_keys_down[2] = {false, false};
bool g_stop_button_down = false, g_stop_pad_down = false;  // the STOP button; the gamepad's B
// Presses on STOP that stopped already (on_mouse_button): ImGui's click on each one's release is the same
// Stop, not a second one (a click logged two stop events: operator tryout). A count, not a flag: the
// callbacks of a double click can all come in one poll, ahead of ImGui's frames (review). Forgotten at a
// frame with every input handed over, the button up and no click (a press slid off STOP has none), so no
// later click is taken for one.
int g_stop_presses_taken = 0;
void tell_stop_held() {
  if (g_session)
    g_session->controller.stop_held(g_stop_keys_down[0] || g_stop_keys_down[1] || g_stop_button_down ||
                                    g_stop_pad_down);
}

// A STOP that moved or went (a wheel notch scrolled the panel, the status bar's went as the panel's came into
// view) still stops where it was drawn for this long, and Start or HOLD TO DRIVE just moved under the pointer
// is not yet taken as pressed: the operator aims at what was on screen a moment ago (mouse tryout: a click on
// the STOP as drawn, with a notch, landed on Start, 3 in 3; a notch and a click together on text 65 px above
// Start started autonomous driving, 4 in 4). Timed from the frame that moved it, not from the notch's
// callback: a notch queued behind typed text moves it seconds later.
constexpr std::uint64_t kMovedGraceUs = 300000;
// Where the STOP buttons were drawn before they moved or went: (rectangle, until).
std::vector<std::pair<ImVec4, std::uint64_t>> g_recent_stop_rects;
void remember_moved_stop(const ImVec4& drawn) {
  const std::uint64_t now = firmware::monotonic_us();
  std::erase_if(g_recent_stop_rects, [&](const auto& seen) { return seen.second <= now; });
  g_recent_stop_rects.emplace_back(drawn, now + kMovedGraceUs);
}
bool contains(const ImVec4& r, double x, double y) {
  return x >= r.x && x < r.x + r.z && y >= r.y && y < r.y + r.w;
}
// The left button as the hardware has it now, once a frame: HOLD TO DRIVE drives only while it is down (a
// press and release handed over late, behind typed text, drove 70 ms after the release: mouse tryout).
bool g_left_physically_down = false;

void on_cursor_pos(GLFWwindow*, double x, double y) {
  g_pointer_x = x;
  g_pointer_y = y;
}

void on_scroll(GLFWwindow* window, double dx, double dy) {
  double x = g_pointer_x, y = g_pointer_y;
  if (!std::isfinite(x) || !std::isfinite(y)) glfwGetCursorPos(window, &x, &y);
  g_trickle.push({UiInputEvent::Kind::kScroll, 0, 0, 0, 0, 0, float(x), float(y), float(dx), float(dy)});
  g_last_input_us = firmware::monotonic_us();
}

// What a left press at (x, y) is on, as the last frame drew the window: a STOP (the Controls panel's part in
// view, the status bar's, or one drawn there a moment before it moved or went), Start, HOLD TO DRIVE.
int press_target(const ConsoleUi& ui, double x, double y) {
  const std::uint64_t now = firmware::monotonic_us();
  for (const char* name : {"stop", "status stop"})
    if (const auto r = ui.layout.find(name); r != ui.layout.end() && contains(r->second, x, y))
      return kPressOnStop;
  for (const auto& [r, until_us] : g_recent_stop_rects)
    if (now < until_us && contains(r, x, y)) return kPressOnStop;
  for (const auto& [name, target] :
       {std::pair{"start", kPressOnStart}, {"hold to drive", kPressOnHoldToDrive}})
    if (const auto r = ui.layout.find(name); r != ui.layout.end() && contains(r->second, x, y)) {
      const auto since = g_shown_since.find(name);
      const bool settled = since != g_shown_since.end() && now >= since->second.second + kMovedGraceUs;
      return settled ? target : kPressOnMoved;
    }
  return kPressOnOther;
}

void on_mouse_button(GLFWwindow* window, int button, int action, int mods) {
  double x = g_pointer_x, y = g_pointer_y;
  if (!std::isfinite(x) || !std::isfinite(y)) glfwGetCursorPos(window, &x, &y);  // no motion seen yet
  const bool left_press = button == GLFW_MOUSE_BUTTON_LEFT && action == GLFW_PRESS;
  const int target = left_press && g_ui ? press_target(*g_ui, x, y) : kPressOnOther;
  g_trickle.push({UiInputEvent::Kind::kMouseButton, button, 0, action, mods, 0, float(x), float(y), 0, 0,
                  target, g_operator_stops});
  g_last_input_us = firmware::monotonic_us();
  // A press on the STOP button stops at once, as Esc does: ImGui sees the click only when the input queued
  // before it has been handed over, a frame a character of typed text (review). Held, it refuses Start.
  if (button != GLFW_MOUSE_BUTTON_LEFT || !g_session || !g_ui) return;
  if (action == GLFW_RELEASE) {
    if (g_left_release_positions.size() < 16) g_left_release_positions.emplace_back(float(x), float(y));
    g_stop_button_down = false;
    tell_stop_held();
    return;
  }
  if (target != kPressOnStop) return;
  g_stop_button_down = true;
  ++g_stop_presses_taken;
  tell_stop_held();
  operator_stop(g_session->controller);
}

void on_char(GLFWwindow*, unsigned codepoint) {
  // Every field the console has is a number, and ImGui's number fields drop a ',' unsaid: a look-ahead typed
  // "0,3" became 3 m, a speed "0,1" the top speed (operator tryout). A decimal comma is the decimal point.
  if (codepoint == ',') codepoint = '.';
  g_trickle.push({UiInputEvent::Kind::kChar, 0, 0, 0, 0, codepoint});
  g_last_input_us = firmware::monotonic_us();
}

void on_key(GLFWwindow* window, int key, int scancode, int action, int mods) {
  g_last_input_us = firmware::monotonic_us();
  g_trickle.push({UiInputEvent::Kind::kKey, key, scancode, action, mods, 0});
  if (!g_session) return;
  ConsoleController& c = g_session->controller;
  // Stop wins whatever has the keyboard (issue 11): a spinner being typed into must not swallow the first
  // Esc while autonomous driving goes on.
  if (key == GLFW_KEY_ESCAPE || key == GLFW_KEY_SPACE) {
    // Held (its auto-repeat included), Start is refused; released, it may start again.
    g_stop_keys_down[key == GLFW_KEY_SPACE] = action != GLFW_RELEASE;
    tell_stop_held();
    if (action == GLFW_PRESS) {
      operator_stop(c);
      g_drop_text_field = text_field_has_keyboard();
    }
    return;
  }
  // F5 types nothing into a field: it is Start wherever the keyboard is (it was swallowed, without a word,
  // while a spinner was being edited). Start remains a request the engine may refuse.
  if (key == GLFW_KEY_F5 && action == GLFW_PRESS) {
    c.start();
    return;
  }
  if (text_field_has_keyboard()) {  // a spinner is being typed into: the arrows are its own
    if (action == GLFW_PRESS && glfwGetWindowAttrib(window, GLFW_FOCUSED) &&
        (key == GLFW_KEY_UP || key == GLFW_KEY_DOWN || key == GLFW_KEY_LEFT || key == GLFW_KEY_RIGHT))
      c.drive_key_while_typing(key == GLFW_KEY_UP     ? DriveKey::kForward
                               : key == GLFW_KEY_DOWN ? DriveKey::kBackward
                               : key == GLFW_KEY_LEFT ? DriveKey::kLeft
                                                      : DriveKey::kRight);
    return;
  }
  const bool down = action != GLFW_RELEASE;
  // Presses reach an unfocused window too (X's pointer-root focus, with the pointer over us): they must not
  // undo the focus-loss stop. Releases always count.
  if (down && !glfwGetWindowAttrib(window, GLFW_FOCUSED)) return;
  const std::uint64_t t = now_us();
  switch (key) {
    case GLFW_KEY_UP:
      c.key(DriveKey::kForward, down, t);
      break;
    case GLFW_KEY_DOWN:
      c.key(DriveKey::kBackward, down, t);
      break;
    case GLFW_KEY_LEFT:
      c.key(DriveKey::kLeft, down, t);
      break;
    case GLFW_KEY_RIGHT:
      c.key(DriveKey::kRight, down, t);
      break;
    default:
      break;
  }
}

void on_focus(GLFWwindow* window, int focused) {
  g_trickle.push({UiInputEvent::Kind::kFocus, 0, 0, focused, 0, 0});
  // Never drive a window nobody is looking at. Said (shown and logged through the engine's events, like every
  // other notice) only when it released something: an idle window losing the focus, as every window does
  // under a desktop without a window manager, is no news.
  if (!focused) {  // their releases go to another window now
    g_stop_keys_down[0] = g_stop_keys_down[1] = g_stop_button_down = false;
    tell_stop_held();
  }
  if (!focused && g_session && g_session->controller.focus_lost())
    g_session->runner.post(
        [](Engine& e) { e.operator_notice("window lost focus: manual driving released"); });
  // An arrow already down as the focus comes (pressed elsewhere, or held through a focus loss) is not a
  // press in this window: X's auto-repeat would drive the robot from it (operator tryout).
  bool down[4] = {false, false, false, false};
  if (focused && g_session && arrows_physically_down(window, down)) g_session->controller.focus_gained(down);
}

void upload_video(ConsoleUi& ui, const EngineSnapshot& s, const AumerConfig& config) {
  // Drawn again when the camera goes down or stops sending, not only for a new frame: the last frame came
  // before the fault, and was shown bright, its green estimate as fresh as ever (operator tryout).
  const bool stale = !s.camera_fault.empty() || s.now_us > s.frame_capture_us + 1000000;
  if (s.frame.empty() || (s.frame_sequence == ui.shown_frame && stale == ui.shown_stale)) return;
  ui.shown_frame = s.frame_sequence;
  ui.shown_stale = stale;
  vision::PoseEstimate none;
  none.error = "no estimate yet";
  cv::Mat bgr = draw_estimate_overlay(s.frame, {config.camera, config.mount.roll_rad},
                                      s.estimate ? *s.estimate : none, s.estimate_accepted);
  if (stale) bgr *= 0.4;  // the last frame of a camera that is down or silent: stale, dimmed
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  if (!ui.video_texture) glGenTextures(1, &ui.video_texture);
  glBindTexture(GL_TEXTURE_2D, ui.video_texture);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB, rgb.cols, rgb.rows, 0, GL_RGB, GL_UNSIGNED_BYTE, rgb.data);
  ui.texture_w = rgb.cols;
  ui.texture_h = rgb.rows;
}

// Seconds since the last frame the filter took; infinite before any.
double vision_age_s(const EngineSnapshot& s) {
  return s.last_taken_capture_us ? (double(s.now_us) - double(s.last_taken_capture_us)) * 1e-6 : INFINITY;
}

bool pose_stale(const EngineSnapshot& s) {
  return pose_is_stale(s.pose_known, s.link == hal::LinkState::kUp, vision_age_s(s));
}

void record_history(ConsoleUi& ui, const EngineSnapshot& s, const ConsoleSession& session) {
  const double t = s.now_us * 1e-6;
  if (t - ui.last_sample_s < 0.1) return;
  ui.last_sample_s = t;
  // Before the first fix the pose is dead reckoning from wherever the robot was set down: not plotted, nor
  // trailed on the map, as a measured one (tryout: a heading trace and "+0.000 m" with the camera missing).
  // Nor is a pose held without odometry or vision (pose_is_stale): a gap, not fresh samples of it.
  if (s.pose_known && !pose_stale(s)) {
    ui.heading_deg.add(t, s.pose.heading_rad * kRadToDeg);
    ui.lateral_error_m.add(t, s.pose.x_m - s.tuning.lateral_target_m);
    ui.sigma_x_m.add(t, s.sigma_x_m);
  } else {  // the band and its series sample together (plot() pairs them by index)
    ui.heading_deg.gap(t);
    ui.lateral_error_m.gap(t);
    ui.sigma_x_m.gap(t);
  }
  if (s.telemetry && s.link == hal::LinkState::kUp) {
    ui.left_radps.add(t, s.telemetry->left_speed_mradps * 1e-3);
    ui.right_radps.add(t, s.telemetry->right_speed_mradps * 1e-3);
  } else {
    ui.left_radps.gap(t);
    ui.right_radps.gap(t);
  }
  if (s.power.known)
    ui.battery_v.add(t, s.power.voltage_v);
  else
    ui.battery_v.gap(t);
  auto add_trail = [](std::deque<ImVec2>& trail, double x, double y) {
    if (trail.empty() || std::hypot(trail.back().x - x, trail.back().y - y) > 0.02)
      trail.push_back(ImVec2(x, y));
    if (trail.size() > 4000) trail.pop_front();
  };
  if (s.pose_known) add_trail(ui.trail_estimate, s.pose.x_m, s.pose.y_m);
  if (session.robot.sim) {
    const vision::VehiclePose p = session.robot.sim->pose();
    add_trail(ui.trail_true, p.x_m, p.y_m);
  }
}

// A small line plot of one or two series over the last minute. The header says the current value and the
// range (outside the trace, so the trace never covers it); a zero line and a time axis (seconds before now)
// make it read at a glance. `band`, when given, is a σ drawn as ±2σ around `a` (the filter's uncertainty).
// `no_data` is what the header says when the series has never had a sample.
void plot(const char* title, const Series& a, const Series* b, const Series* band, ImVec2 size, double now_s,
          const char* unit, float min_span, const char* format, const char* no_data = "no data") {
  const char* point = std::strchr(format, '.');
  const int decimals = point && std::isdigit(static_cast<unsigned char>(point[1])) ? point[1] - '0' : 0;
  auto last = [&](const Series& s) { return s.last() ? readout(s.last()->second, decimals) : NAN; };
  char header[160];
  // A series that has stopped (no telemetry: the link lost) must not read as the present value: the wheels'
  // header said +2.30 rad/s with the link silent (operator tryout).
  const double age_s = a.last() ? now_s - a.last()->first : INFINITY;
  auto make_header = [&](const std::string& name, const char* between = " / ") {
    if (age_s > 1.0) {
      if (std::isfinite(age_s))
        std::snprintf(header, sizeof header, "%s  no data for %.0f s", name.c_str(), age_s);
      else
        std::snprintf(header, sizeof header, "%s  %s", name.c_str(), no_data);
    } else if (b) {
      const std::string two = std::string("%s  ") + format + between + format + " %s";
      std::snprintf(header, sizeof header, two.c_str(), name.c_str(), last(a), last(*b), unit);
    } else {
      const std::string one = std::string("%s  ") + format + " %s";
      std::snprintf(header, sizeof header, one.c_str(), name.c_str(), last(a), unit);
    }
  };
  make_header(title);
  // In a narrow window (1024 px) the value must stay in view and off the next plot: the title's note in
  // parentheses goes first.
  const std::string full_title(title);
  if (const auto note = full_title.find(" (");
      note != std::string::npos && ImGui::CalcTextSize(header).x > size.x)
    make_header(full_title.substr(0, note));
  // Narrower still (800 px: "wheels L/R +0.00 / +0.00 r"): the title's first word, the two values closer.
  if (ImGui::CalcTextSize(header).x > size.x) make_header(full_title.substr(0, full_title.find(" ")), "/");
  float lo = 1e9f, hi = -1e9f;
  auto widen = [&](float v) {
    if (std::isnan(v)) return;  // a gap
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  };
  for (const Series* s : {&a, b})
    if (s)
      for (const auto& [t, v] : s->samples)
        widen(v);
  // The band widens the scale only over its last seconds: the wide σ before the first fix would otherwise
  // flatten the error to a line for the whole minute of history (an operator tryout). Older band is clipped.
  constexpr double kBandScaleS = 10.0;
  if (band && band->samples.size() == a.samples.size())
    for (std::size_t i = 0; i < a.samples.size(); ++i) {
      if (a.samples[i].first < now_s - kBandScaleS) continue;
      widen(a.samples[i].second + 2 * band->samples[i].second);
      widen(a.samples[i].second - 2 * band->samples[i].second);
    }
  if (lo > hi) {
    lo = -1;
    hi = 1;
  }
  if (hi - lo < min_span) {  // sensor noise must not look like a swing
    const float mid = 0.5f * (lo + hi);
    lo = mid - 0.5f * min_span;
    hi = mid + 0.5f * min_span;
  }
  ImGui::TextUnformatted(header);
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  ImDrawList* draw = ImGui::GetWindowDrawList();
  draw->AddRectFilled(origin, ImVec2(origin.x + size.x, origin.y + size.y), IM_COL32(25, 28, 34, 255));
  auto to_screen = [&](double t, float v) {
    return ImVec2(origin.x + float((t - (now_s - kHistoryS)) / kHistoryS) * size.x,
                  origin.y + size.y - (v - lo) / (hi - lo) * (size.y - 4) - 2);
  };
  draw->PushClipRect(origin, ImVec2(origin.x + size.x, origin.y + size.y), true);
  // Time grid every 15 s; the zero line when zero is in range.
  for (int ago = 15; ago < kHistoryS; ago += 15) {
    const float x = to_screen(now_s - ago, 0).x;
    draw->AddLine(ImVec2(x, origin.y), ImVec2(x, origin.y + size.y), IM_COL32(45, 48, 56, 255));
  }
  if (lo < 0 && hi > 0)
    draw->AddLine(ImVec2(origin.x, to_screen(now_s, 0).y), ImVec2(origin.x + size.x, to_screen(now_s, 0).y),
                  IM_COL32(140, 140, 150, 200), 1.0f);
  if (band && band->samples.size() == a.samples.size() && a.samples.size() > 1) {
    for (std::size_t i = 1; i < a.samples.size(); ++i) {
      const auto& [t0, v0] = a.samples[i - 1];
      const auto& [t1, v1] = a.samples[i];
      if (std::isnan(v0) || std::isnan(v1)) continue;
      const float s0 = 2 * band->samples[i - 1].second, s1 = 2 * band->samples[i].second;
      const ImVec2 quad[4] = {to_screen(t0, v0 + s0), to_screen(t1, v1 + s1), to_screen(t1, v1 - s1),
                              to_screen(t0, v0 - s0)};
      draw->AddConvexPolyFilled(quad, 4, IM_COL32(90, 200, 255, 60));
    }
  }
  const ImU32 colours[2] = {IM_COL32(90, 200, 255, 255), IM_COL32(255, 170, 60, 255)};
  int index = 0;
  for (const Series* s : {&a, b}) {
    if (s && s->samples.size() > 1) {
      // One line per run of samples: a gap (wheel speeds while the link was down) stays a gap, not a
      // straight line across it (operator tryout).
      std::vector<ImVec2> points;
      points.reserve(s->samples.size());
      const auto flush = [&] {
        if (points.size() > 1) draw->AddPolyline(points.data(), int(points.size()), colours[index], 0, 1.5f);
        if (points.size() == 1) draw->AddCircleFilled(points[0], 1.5f, colours[index]);
        points.clear();
      };
      for (const auto& [t, v] : s->samples) {
        if (std::isnan(v))
          flush();
        else
          points.push_back(to_screen(t, v));
      }
      flush();
    }
    ++index;
  }
  // The range as y-axis labels, on a backing drawn over the trace so the trace never hides them.
  for (const auto& [v, y] : {std::pair{hi, origin.y + 1}, std::pair{lo, origin.y + size.y - 14}}) {
    char label[32];
    std::snprintf(label, sizeof label, format, readout(v, decimals));
    const ImVec2 at(origin.x + 3, y), extent = ImGui::CalcTextSize(label);
    draw->AddRectFilled(at, ImVec2(at.x + extent.x + 2, at.y + extent.y), IM_COL32(25, 28, 34, 220));
    draw->AddText(at, IM_COL32(170, 170, 170, 255), label);
  }
  draw->PopClipRect();
  ImGui::Dummy(size);
  // The time axis under the plot: seconds before now.
  const ImVec2 axis = ImGui::GetCursorScreenPos();
  const ImU32 grey = IM_COL32(150, 150, 150, 255);
  draw->AddText(axis, grey, "-60 s");
  for (int ago : {45, 30, 15}) {
    char tick[16];
    std::snprintf(tick, sizeof tick, "-%d", ago);
    const float x = to_screen(now_s - ago, 0).x - ImGui::CalcTextSize(tick).x / 2;
    draw->AddText(ImVec2(x, axis.y), grey, tick);
  }
  draw->AddText(ImVec2(origin.x + size.x - ImGui::CalcTextSize("now").x, axis.y), grey, "now");
  ImGui::Dummy(ImVec2(size.x, ImGui::GetTextLineHeight()));
}

// The camera is live when it reports no fault and a frame came in the last second: a source that never opened
// (or went quiet) without saying so is not shown as up.
bool camera_live(const EngineSnapshot& s) {
  return s.camera_fault.empty() && s.frames > 0 && s.now_us >= s.frame_capture_us &&
         s.now_us - s.frame_capture_us < 1000000;
}

std::string camera_state(const EngineSnapshot& s) {
  if (!s.camera_fault.empty()) return "CAMERA DOWN: " + s.camera_fault;
  if (s.frames == 0) return "NO FRAMES from the camera";
  char text[64];
  std::snprintf(text, sizeof text, "NO FRAMES for %.0f s", (s.now_us - s.frame_capture_us) * 1e-6);
  return text;
}

// One swatch and its meaning, for the video's legend.
void legend_item(ImU32 colour, const char* text) {
  const ImVec2 at = ImGui::GetCursorScreenPos();
  const float h = ImGui::GetTextLineHeight();
  ImGui::GetWindowDrawList()->AddRectFilled(ImVec2(at.x, at.y + h * 0.3f), ImVec2(at.x + 14, at.y + h * 0.7f),
                                            colour);
  ImGui::Dummy(ImVec2(16, h));
  ImGui::SameLine(0, 2);
  ImGui::TextUnformatted(text);
}

void draw_video(ConsoleUi& ui, const EngineSnapshot& s, float width) {
  const float height = ui.video_texture ? width * ui.texture_h / std::max(1, ui.texture_w) : width * 0.75f;
  const ImVec2 at = ImGui::GetCursorScreenPos();
  if (ui.video_texture)
    ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(ui.video_texture)),
                 ImVec2(width, height));
  else
    ImGui::Dummy(ImVec2(width, height));
  const bool camera_down = !camera_live(s);
  if (camera_down) {
    // Written across the (stale) picture: nobody should read the last frame as live.
    const std::string text = camera_state(s);
    ImDrawList* draw = ImGui::GetWindowDrawList();
    const ImVec2 extent = ImGui::CalcTextSize(text.c_str(), nullptr, false, width - 20);
    const ImVec2 box(at.x + (width - extent.x) / 2, at.y + (height - extent.y) / 2);
    draw->AddRectFilled(ImVec2(box.x - 8, box.y - 6), ImVec2(box.x + extent.x + 8, box.y + extent.y + 6),
                        IM_COL32(120, 20, 20, 230));
    draw->AddText(nullptr, 0, box, IM_COL32(255, 255, 255, 255), text.c_str(), nullptr, width - 20);
  }
  // One truth: green only for an estimate the filter took; an estimate it gated out is amber, never valid.
  const bool ok = s.estimate && s.estimate->ok;
  const bool valid = ok && s.estimate_accepted && !camera_down;
  const ImVec4 green(0.3f, 1, 0.3f, 1), amber(1, 0.7f, 0.2f, 1), red(1, 0.4f, 0.3f, 1);
  std::string status = camera_down            ? (s.camera_fault.empty() ? "NO FRAMES" : "CAMERA DOWN")
                       : !s.estimate          ? "NO FRAME YET"
                       : !ok                  ? "NO POSE: " + s.estimate->error
                       : !s.estimate_accepted ? "REJECTED by the filter"
                       : s.estimate->tracked  ? "POSE (narrow search)"
                                              : "POSE (full search)";
  char timing[96];
  // With the camera down there is no rate and no latency now: the last frame's figures read as the present
  // ones (operator tryout: "CAMERA DOWN 30.8 fps").
  if (camera_down && !s.estimate)
    std::snprintf(timing, sizeof timing, " 0 fps");
  else if (camera_down)
    std::snprintf(timing, sizeof timing, " 0 fps  (the last frame's estimate %.1f ms)", s.estimate_ms);
  else
    std::snprintf(timing, sizeof timing, " %.1f fps  estimate %.1f ms  frame to wheels %.0f ms",
                  s.frame_rate_hz, s.estimate_ms, s.capture_to_command_s * 1e3);
  // A long reason (NO POSE: …) wraps, and the timing then takes its own line: nothing is cut at the edge. The
  // block keeps the height of three lines whatever it holds, so that the legend and the plots below stay put
  // when answers and refusals alternate (an operator tryout saw them jump 30 px from frame to frame).
  const float block_top_y = ImGui::GetCursorPosY();
  ImGui::PushStyleColor(ImGuiCol_Text, valid ? green : ok ? amber : red);
  ImGui::TextWrapped("%s", status.c_str());
  ImGui::PopStyleColor();
  const float both_px = ImGui::CalcTextSize(status.c_str()).x + ImGui::CalcTextSize(timing).x;
  if (both_px < ImGui::GetContentRegionAvail().x) ImGui::SameLine(0, 0);
  ImGui::TextWrapped("%s", timing);
  if (ok)
    ImGui::TextColored(valid ? ImVec4(0.85f, 0.85f, 0.85f, 1) : amber,
                       "vision: heading %+.2f deg  lateral %+.3f m  elevation %.1f deg",
                       readout(s.estimate->heading_rad * kRadToDeg, 2), readout(s.estimate->lateral_m, 3),
                       s.estimate->elevation_rad * kRadToDeg);
  else if (camera_down && s.frames)
    ImGui::TextUnformatted("the picture is the last frame before the camera stopped");
  const float block_end_y = block_top_y + 3 * ImGui::GetTextLineHeightWithSpacing();
  // Set, not filled: the lines of one wrapped text have no item spacing between them, so a filler reckoned
  // in items came out 4 px short after a two-line refusal.
  if (ImGui::GetCursorPosY() < block_end_y) ImGui::SetCursorPosY(block_end_y);
  // What the overlay's marks mean (overlay.cpp: BGR (0,200,0), (0,140,255), (255,80,0)).
  // An item that would run past the edge takes the next line (800 px: "(arrow: off imag").
  bool first = true;
  for (const auto& [colour, text] :
       {std::pair{IM_COL32(0, 200, 0, 255), "runners found"},
        std::pair{IM_COL32(255, 140, 0, 255), "hypothetical points (arrow: off image)"},
        std::pair{IM_COL32(0, 80, 255, 255), "to the VP"}}) {
    const float item_px = 18 + ImGui::CalcTextSize(text).x;
    if (!first && ImGui::GetItemRectMax().x + 12 + item_px <=
                      ImGui::GetWindowPos().x + ImGui::GetWindowContentRegionMax().x)
      ImGui::SameLine(0, 12);
    first = false;
    legend_item(colour, text);
  }
}

void draw_map(ConsoleUi& ui, const EngineSnapshot& s, const ConsoleSession& session, ImVec2 size) {
  const ImVec2 origin = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("map", size, ImGuiButtonFlags_MouseButtonLeft);
  const bool hovered = ImGui::IsItemHovered();
  MapView& v = ui.map;
  ImGuiIO& io = ImGui::GetIO();
  if (hovered && io.MouseWheel != 0) v.metres_per_px *= std::pow(0.85, io.MouseWheel);
  v.metres_per_px = std::clamp(v.metres_per_px, 0.001, 0.2);
  if (ImGui::IsItemActive() && ImGui::IsMouseDragging(ImGuiMouseButton_Left)) {
    v.centre_x_m -= io.MouseDelta.x * v.metres_per_px;
    v.centre_y_m += io.MouseDelta.y * v.metres_per_px;
    v.follow = false;
  }
  if (v.follow) {
    // The robot icon stays put (low in the view, looking ahead); only the world moves under it.
    v.centre_x_m = s.pose.x_m;
    v.centre_y_m = s.pose.y_m + 0.25 * size.y * v.metres_per_px;
  }
  const ImVec2 centre(origin.x + size.x / 2, origin.y + size.y / 2);
  auto to_screen = [&](double x, double y) {
    return ImVec2(centre.x + float((x - v.centre_x_m) / v.metres_per_px),
                  centre.y - float((y - v.centre_y_m) / v.metres_per_px));
  };
  ui.cursor_world = hovered ? ImVec2(float(v.centre_x_m + (io.MousePos.x - centre.x) * v.metres_per_px),
                                     float(v.centre_y_m - (io.MousePos.y - centre.y) * v.metres_per_px))
                            : ImVec2(NAN, NAN);
  ImDrawList* draw = ImGui::GetWindowDrawList();
  draw->PushClipRect(origin, ImVec2(origin.x + size.x, origin.y + size.y), true);
  draw->AddRectFilled(origin, ImVec2(origin.x + size.x, origin.y + size.y), IM_COL32(20, 22, 26, 255));
  const double y_lo = v.centre_y_m - size.y * v.metres_per_px, y_hi = v.centre_y_m + size.y * v.metres_per_px;
  const double x_lo = v.centre_x_m - size.x * v.metres_per_px, x_hi = v.centre_x_m + size.x * v.metres_per_px;
  // Half-metre grid (so follow mode shows the motion), corridor walls (2 m corridor, §7.2.1), runners and the
  // desired line.
  for (double y = std::floor(y_lo); y <= y_hi; y += 0.5)
    draw->AddLine(to_screen(x_lo, y), to_screen(x_hi, y), IM_COL32(45, 48, 55, 255));
  for (double x = std::floor(x_lo); x <= x_hi; x += 0.5)
    draw->AddLine(to_screen(x, y_lo), to_screen(x, y_hi), IM_COL32(45, 48, 55, 255));
  for (double x : {-1.0, 1.0})
    draw->AddLine(to_screen(x, y_lo), to_screen(x, y_hi), IM_COL32(150, 150, 150, 255), 2.0f);
  const double half_spacing = session.config.scene.runner_spacing_m / 2;
  for (double x : {-half_spacing, half_spacing})
    draw->AddLine(to_screen(x, y_lo), to_screen(x, y_hi), IM_COL32(70, 70, 90, 255), 1.0f);
  draw->AddLine(to_screen(s.tuning.lateral_target_m, y_lo), to_screen(s.tuning.lateral_target_m, y_hi),
                IM_COL32(60, 200, 90, 200), 1.5f);
  // World axes at the origin: X_w right (red), Y_w along the corridor (green).
  draw->AddLine(to_screen(0, 0), to_screen(0.5, 0), IM_COL32(230, 60, 60, 255), 2.5f);
  draw->AddLine(to_screen(0, 0), to_screen(0, 0.5), IM_COL32(60, 230, 60, 255), 2.5f);
  draw->AddText(to_screen(0.52, 0.02), IM_COL32(230, 60, 60, 255), "X_w");
  draw->AddText(to_screen(0.02, 0.52), IM_COL32(60, 230, 60, 255), "Y_w");
  auto trail = [&](const std::deque<ImVec2>& points, ImU32 colour) {
    std::vector<ImVec2> screen;
    screen.reserve(points.size());
    for (const ImVec2& p : points)
      screen.push_back(to_screen(p.x, p.y));
    if (screen.size() > 1) draw->AddPolyline(screen.data(), int(screen.size()), colour, 0, 1.5f);
  };
  trail(ui.trail_true, IM_COL32(200, 200, 200, 160));
  trail(ui.trail_estimate, IM_COL32(90, 200, 255, 255));
  if (s.spline_valid) {
    std::vector<ImVec2> curve;
    for (int i = 0; i <= 40; ++i) {
      const Eigen::Vector2d p = s.spline.position(i / 40.0);
      curve.push_back(to_screen(p.x(), p.y()));
    }
    draw->AddPolyline(curve.data(), int(curve.size()),
                      s.spline_degenerate ? IM_COL32(255, 80, 80, 255) : IM_COL32(255, 200, 60, 255), 0,
                      2.0f);
  }
  // The robot: a wheel-base-wide body pointing along its heading (heading CCW from Y_w).
  auto body = [&](double x, double y, double heading, ImU32 fill, ImU32 outline) {
    const double c = std::cos(heading), sn = std::sin(heading);
    auto at = [&](double right, double forward) {  // vehicle frame → world
      return to_screen(x + right * c - forward * sn, y + right * sn + forward * c);
    };
    const ImVec2 pts[5] = {at(-0.22, -0.15), at(0.22, -0.15), at(0.22, 0.2), at(0.0, 0.33), at(-0.22, 0.2)};
    draw->AddConvexPolyFilled(pts, 5, fill);
    draw->AddPolyline(pts, 5, outline, ImDrawFlags_Closed, 1.5f);
    // The heading at a glance: a bright nose and a line ahead, readable at any zoom (at least 40 px long).
    const double ahead_m = std::max(0.6, 40 * v.metres_per_px);
    draw->AddLine(at(0.0, 0.0), at(0.0, ahead_m), outline, 2.5f);
    const ImVec2 nose[3] = {at(0.0, ahead_m + 0.08), at(-0.07, ahead_m - 0.05), at(0.07, ahead_m - 0.05)};
    draw->AddTriangleFilled(nose[0], nose[1], nose[2], outline);
  };
  if (session.robot.sim) {
    const vision::VehiclePose p = session.robot.sim->pose();
    body(p.x_m, p.y_m, p.heading_rad, IM_COL32(120, 120, 120, 90), IM_COL32(200, 200, 200, 200));
  }
  // The estimate: blue when the filter has a fix, hollow amber while it only dead-reckons (no pose from
  // vision yet): a pose without confidence is never drawn as valid.
  // Held without odometry or vision: hollow, as no fix is (pose_is_stale).
  if (s.pose_known && pose_stale(s))
    body(s.pose.x_m, s.pose.y_m, s.pose.heading_rad, IM_COL32(0, 0, 0, 0), IM_COL32(120, 200, 255, 255));
  else if (s.pose_known)
    body(s.pose.x_m, s.pose.y_m, s.pose.heading_rad, IM_COL32(40, 120, 200, 200),
         IM_COL32(120, 200, 255, 255));
  else
    body(s.pose.x_m, s.pose.y_m, s.pose.heading_rad, IM_COL32(0, 0, 0, 0), IM_COL32(255, 170, 50, 255));
  // 2σ of the lateral estimate, as a bar across the robot: it widens while the robot drives without vision.
  const float sigma_px = float(2 * s.sigma_x_m / v.metres_per_px);
  if (s.pose_known && sigma_px > 1) {
    const ImVec2 c = to_screen(s.pose.x_m, s.pose.y_m);
    const ImU32 col = IM_COL32(120, 200, 255, 200);
    draw->AddLine(ImVec2(c.x - sigma_px, c.y), ImVec2(c.x + sigma_px, c.y), col, 2.0f);
    draw->AddLine(ImVec2(c.x - sigma_px, c.y - 6), ImVec2(c.x - sigma_px, c.y + 6), col, 2.0f);
    draw->AddLine(ImVec2(c.x + sigma_px, c.y - 6), ImVec2(c.x + sigma_px, c.y + 6), col, 2.0f);
  }
  // Scale bar: the longest of 0.1, 0.2, 0.5, 1, 2, 5 m under a fifth of the width.
  double bar_m = 0.1;
  for (double candidate : {0.2, 0.5, 1.0, 2.0, 5.0})
    if (candidate / v.metres_per_px <= size.x / 5) bar_m = candidate;
  const float bar_px = float(bar_m / v.metres_per_px);
  const ImVec2 bar_at(origin.x + size.x - bar_px - 12, origin.y + size.y - 10);
  draw->AddLine(bar_at, ImVec2(bar_at.x + bar_px, bar_at.y), IM_COL32(230, 230, 230, 255), 2.0f);
  for (float x : {bar_at.x, bar_at.x + bar_px})
    draw->AddLine(ImVec2(x, bar_at.y - 5), ImVec2(x, bar_at.y + 1), IM_COL32(230, 230, 230, 255), 2.0f);
  char bar_label[16];
  std::snprintf(bar_label, sizeof bar_label, bar_m < 1 ? "%.1f m" : "%.0f m", bar_m);
  draw->AddText(ImVec2(bar_at.x + bar_px / 2 - ImGui::CalcTextSize(bar_label).x / 2, bar_at.y - 20),
                IM_COL32(230, 230, 230, 255), bar_label);
  // The legend, item by item, wrapping to a second line rather than running off the map.
  {
    ImVec2 at(origin.x + 6, origin.y + 4);
    const std::pair<const char*, ImU32> items[] = {{"estimate (bar: 2 sigma)", IM_COL32(120, 200, 255, 255)},
                                                   {"true", IM_COL32(200, 200, 200, 255)},
                                                   {"spline", IM_COL32(255, 200, 60, 255)},
                                                   {"target", IM_COL32(60, 200, 90, 255)}};
    for (const auto& [text, colour] : items) {
      if (!session.robot.sim && std::string(text) == "true") continue;
      const float w = ImGui::CalcTextSize(text).x;
      if (at.x + w > origin.x + size.x - 6) at = ImVec2(origin.x + 6, at.y + ImGui::GetTextLineHeight() + 2);
      // On a backing of the map's own colour: the grid was drawn through the text (operator tryout).
      draw->AddRectFilled(ImVec2(at.x - 2, at.y), ImVec2(at.x + w + 2, at.y + ImGui::GetTextLineHeight()),
                          IM_COL32(20, 22, 26, 220));
      draw->AddText(at, colour, text);
      at.x += w + ImGui::CalcTextSize("   ").x;
    }
  }
  draw->AddText(ImVec2(origin.x + 6, origin.y + size.y - 18), IM_COL32(150, 150, 150, 255),
                map_footer(s.pose_known, s.link == hal::LinkState::kUp, vision_age_s(s)));
  draw->PopClipRect();
}

const char* battery_state_name(char state) {
  return state == 'F' ? "full" : state == 'H' ? "half" : state == 'L' ? "LOW" : "EMPTY";
}

ImVec4 battery_colour(char state) {
  switch (state) {
    case 'F':
      return ImVec4(0.2f, 0.75f, 0.3f, 1);
    case 'H':
      return ImVec4(0.65f, 0.75f, 0.2f, 1);
    case 'L':
      return ImVec4(0.9f, 0.55f, 0.1f, 1);
    default:
      return ImVec4(0.85f, 0.15f, 0.15f, 1);
  }
}

// The STOP button, red whatever the pointer does (it turned the blue of every other button when hovered,
// operator tryout): lighter when hovered, darker when held. Its press has stopped already (on_mouse_button,
// which finds it under `name` in the layout: the part of it in view, and nothing when none is); the click on
// its release is that Stop, not a second one.
bool g_stop_clicked_this_frame = false;  // a STOP's click this frame (end_stop_buttons_frame)
void stop_button(ConsoleUi& ui, ConsoleController& c, const char* name, const char* label, ImVec2 size) {
  ImGui::PushStyleColor(ImGuiCol_Button, ImVec4(0.6f, 0.15f, 0.15f, 1));
  ImGui::PushStyleColor(ImGuiCol_ButtonHovered, ImVec4(0.75f, 0.2f, 0.2f, 1));
  ImGui::PushStyleColor(ImGuiCol_ButtonActive, ImVec4(0.45f, 0.1f, 0.1f, 1));
  if (ImGui::Button(label, size)) {
    g_stop_clicked_this_frame = true;
    if (g_stop_presses_taken > 0)
      --g_stop_presses_taken;
    else
      operator_stop(c);
  }
  ImGui::PopStyleColor(3);
  const std::optional<ImVec4> shown = shown_item_rect();
  // Where it was drawn at the last frame (the panel's was taken out of the layout as its frame began).
  std::optional<ImVec4> before = std::strcmp(name, "stop") == 0 ? ui.stop_drawn_before : std::nullopt;
  if (const auto it = ui.layout.find(name); it != ui.layout.end()) before = it->second;
  if (before && (!shown || !same_rect(*before, *shown)))
    remember_moved_stop(*before);  // moved (scrolled): where it was drawn still stops for a moment
  if (shown)
    ui.layout[name] = *shown;
  else
    ui.layout.erase(name);  // scrolled away: not clickable unseen
}
// After every STOP of the frame is drawn: the presses taken are forgotten at a frame with every input handed
// over, the button up and no click (a press slid off STOP has none), so no later click is taken for one.
// Once a frame, not in each button (review: with two STOPs, the panel's forgot the press before the status
// bar's saw its click, and one click stopped twice).
void end_stop_buttons_frame() {
  if (!g_stop_clicked_this_frame && !ImGui::IsMouseDown(ImGuiMouseButton_Left) && g_trickle.empty())
    g_stop_presses_taken = 0;
  g_stop_clicked_this_frame = false;
  // The handed press's release has been processed: no later click or hold is that press's.
  if (!g_button_handed_down[ImGuiMouseButton_Left]) g_handed_left_press_target = kPressOnOther;
}

void draw_controls(ConsoleUi& ui, const EngineSnapshot& s, ConsoleSession& session) {
  ConsoleController& c = session.controller;
  // Until drawn below: a panel that draws nothing leaves the status bar's STOP and battery, and no stale
  // rectangle to click.
  ui.stop_in_view = ui.battery_in_view = ui.notice_in_view = false;
  if (const auto stop = ui.layout.find("stop"); stop != ui.layout.end()) {
    ui.stop_drawn_before = stop->second;
    ui.layout.erase(stop);
  } else {
    ui.stop_drawn_before.reset();
  }
  ui.layout.erase("start");  // pressed only where drawn this frame (press_target)
  ui.layout.erase("hold to drive");
  if (!ImGui::BeginTable("controls", 2, ImGuiTableFlags_SizingStretchSame)) {
    // Nothing drawn: the STOP that was there still stops for a moment, and nothing else is there to press.
    if (ui.stop_drawn_before) remember_moved_stop(*ui.stop_drawn_before);
    g_shown_since.clear();
    return;
  }
  ImGui::TableNextColumn();
  // Manual driving. The thesis' two sliders (listing C.2) are the mouse-only drive: speed with reverse and
  // steering, driving only while the button under them is held (the same lease as a key).
  section("Manual driving");
  // The units in the sliders' text, not their labels: at 800 px the labels' 96 px left the sliders 75 px.
  ImGui::PushItemWidth(-ImGui::CalcTextSize("speed").x - ImGui::GetStyle().ItemInnerSpacing.x);
  // The speed's range is the drive train's top speed (§4.3.4). AlwaysClamp: a value typed after Ctrl+click
  // (3 m/s, 9 rad/s in an operator tryout) is held to the range, as dragging is.
  const float top_mps =
      float(session.config.vehicle.max_wheel_speed_radps * session.config.vehicle.wheel_radius_m);
  slider_typed_on_enter("speed", &ui.drive_v_mps, -top_mps, top_mps, "%+.2f m/s");
  mark(ui, "speed slider");
  // Right is a right turn, and its text says which way in words: "+0.50" on the right was a left turn
  // (operator tryout). A value typed after Ctrl+click is the turn to the right too.
  const std::string turn_text = turn_slider_text(ui.drive_turn_right_radps);
  slider_typed_on_enter("turn", &ui.drive_turn_right_radps, -1.0f, 1.0f, turn_text.c_str());
  mark(ui, "turn slider");
  ImGui::PopItemWidth();
  const double arrow_speed_mps = std::max(0.02, std::abs(double(ui.drive_v_mps)));
  c.lease().set_speed(arrow_speed_mps);  // the arrows' speed
  ImGui::Button("HOLD TO DRIVE", ImVec2(-1, 0));
  if (mark_shown(ui, "hold to drive") && g_handed_left_press_target == kPressOnHoldToDrive)
    g_handed_left_press_target = kPressOnMoved;  // moved under a held press (review: it drove again at once)
  // Held on the button: slid off it, it is let go (operator tryout: it drove on, the button drawn released);
  // back on it with the button still down, a press again.
  // And only for a press made on it as shown (g_handed_left_press_target): one made elsewhere, taken by ImGui
  // on a layout scrolled since, drives nothing.
  const bool hold_pressed = ImGui::IsItemActive() && ImGui::IsItemHovered() && g_left_physically_down;
  const bool hold_taken = g_handed_left_press_target == kPressOnHoldToDrive && !stopped_since_handed_press();
  const bool drive_held = hold_pressed && hold_taken;
  if (drive_held) g_said_hold_not_taken = true;
  // Held and not taken: said once a press, as Start's click is (review: it was drawn held, and nothing said
  // why the robot did not move).
  if (hold_pressed && !hold_taken && !g_said_hold_not_taken) {
    g_said_hold_not_taken = true;
    const char* why =
        stopped_since_handed_press() ? "a Stop came after its press" : "it had just moved under the pointer";
    session.runner.post([why](Engine& e) {
      e.operator_notice(std::string("HOLD TO DRIVE not taken: ") + why + "; let go and press again");
    });
  }
  const ImVec2 pointer_delta = ImGui::GetIO().MouseDelta;
  if (drive_held && (pointer_delta.x != 0 || pointer_delta.y != 0)) c.pointer_moved(now_us());
  c.pointer(drive_held, ui.drive_v_mps, omega_from_turn_right_radps(ui.drive_turn_right_radps), now_us());
  char arrows[48], v[32], omega[32];
  std::snprintf(arrows, sizeof arrows, "or arrows (%.2f m/s);", arrow_speed_mps);
  text_pair(arrows, "gamepad: LB");
  std::snprintf(v, sizeof v, "v %+.2f m/s", readout(s.cmd_v_mps, 2));
  std::snprintf(omega, sizeof omega, "omega %+.2f rad/s", readout(s.cmd_omega_radps, 2));
  text_pair(v, omega);
  const std::string scaled = manual_scaling_note(s.mode == control::Mode::kManual, s.manual_v_mps,
                                                 s.manual_omega_radps, s.cmd_v_mps, s.cmd_omega_radps);
  // On a line of its own that is kept when empty: STOP below it must not move as the drive is scaled.
  if (!scaled.empty()) {
    ImGui::TextColored(ImVec4(1, 0.7f, 0.2f, 1), "%s", scaled.c_str());
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip(
          "the drive asked for is beyond a wheel's top speed: both are scaled down, the curve kept");
  } else {
    ImGui::Dummy(ImVec2(1, ImGui::GetTextLineHeight()));
  }
  // Autonomous.
  section("Autonomous");
  const bool running = s.mode == control::Mode::kAuto;
  const char *start_label = "Start (F5)", *stop_label = "STOP (Esc, Space)";
  const ImGuiStyle& style = ImGui::GetStyle();
  const StartStopLayout buttons =
      start_stop_layout(ImGui::GetContentRegionAvail().x, ImGui::CalcTextSize(start_label).x,
                        ImGui::CalcTextSize(stop_label).x, style.FramePadding.x, style.ItemSpacing.x);
  // Each keeps its colour under the pointer and pressed (STOP turned the blue of every other button when
  // hovered, operator tryout): lighter when hovered, darker when held.
  ImGui::PushStyleColor(ImGuiCol_Button, ImVec4(0.15f, 0.5f, 0.2f, 1));
  ImGui::PushStyleColor(ImGuiCol_ButtonHovered, ImVec4(0.2f, 0.62f, 0.27f, 1));
  ImGui::PushStyleColor(ImGuiCol_ButtonActive, ImVec4(0.1f, 0.4f, 0.15f, 1));
  // Its click starts only when its press was made on Start as shown, and no Stop came after the press; a
  // STOP press's click is that Stop alone.
  if (ImGui::Button(start_label, ImVec2(buttons.same_line ? buttons.start_px : -1, 0)) &&
      g_handed_left_press_target != kPressOnStop) {
    if (g_handed_left_press_target == kPressOnStart && !stopped_since_handed_press())
      c.start();
    else
      session.runner.post([why = stopped_since_handed_press()
                                     ? "a Stop came after its press"
                                     : "it had just moved under the pointer"](Engine& e) {
        e.operator_notice(std::string("Start not taken: ") + why + "; click Start again");
      });
  }
  // Moved while its press is held (a notch, the pointer slid off and back): that press is no longer on it.
  if (mark_shown(ui, "start") && g_handed_left_press_target == kPressOnStart)
    g_handed_left_press_target = kPressOnMoved;
  ImGui::PopStyleColor(3);
  if (buttons.same_line) ImGui::SameLine();
  stop_button(ui, c, "stop", stop_label, ImVec2(-1, 0));
  // Wholly inside the panel, or the status bar has one too (on a 640 × 480 screen the panel scrolled it below
  // its foot, operator tryout).
  const ImRect panel = ImGui::GetCurrentWindow()->InnerClipRect;
  ui.stop_in_view = panel.Contains(ImRect(ImGui::GetItemRectMin(), ImGui::GetItemRectMax()));
  // The engine's present state, then the last thing that happened, with its age: a past event is never
  // read as the present one (issue 11: "runners are out of view" beside a green pose status).
  const bool driven = std::abs(s.cmd_v_mps) > 1e-3 || std::abs(s.cmd_omega_radps) > 1e-3;
  ImGui::TextWrapped("mode %s, %s", running ? "AUTO" : "MANUAL",
                     running             ? control::to_string(s.auto_state)
                     : !s.motors_enabled ? "MOTORS DISABLED"
                     : driven            ? "driving by hand"
                                         : "idle");
  if (running && !s.reason.empty()) text_wrapped_at_most(s.reason, 2);
  // The notice has the room down to the Power section, which keeps its place at the panel's foot whatever
  // the notice says (it moved by a line with the notice's length, operator tryout), and at least three lines.
  // In the window's own coordinates, which scrolling does not change (at 800 × 600 the panel scrolls).
  const float line_px = ImGui::GetTextLineHeight();
  const float notice_top_y = ImGui::GetCursorPosY();
  const float power_top_y = std::max(ImGui::GetWindowHeight() - style.WindowPadding.y - ui.power_block_px,
                                     notice_top_y + 3 * line_px + style.ItemSpacing.y);
  if (!ui.notice.empty()) {
    char age[32];
    std::snprintf(age, sizeof age, "%.0f s ago: ", std::max(0.0, s.now_us * 1e-6 - ui.notice_t_s));
    const std::string text = age + ui.notice;
    // A refusal whole, even past the room (then, on a small screen, Power moves down); other notices cut
    // to the room, whole in a tooltip.
    const ImVec2 notice_min = ImGui::GetCursorScreenPos();
    if (notice_is_refusal(ui.notice))
      ImGui::TextWrapped("%s", text.c_str());
    else
      text_wrapped_at_most(text,
                           std::max(3, int((power_top_y - notice_top_y - style.ItemSpacing.y) / line_px)));
    ui.notice_in_view = ImGui::GetCurrentWindow()->InnerClipRect.Contains(
        ImRect(notice_min, ImVec2(notice_min.x + 1, notice_min.y + line_px)));
  } else {
    ui.notice_in_view = true;
  }
  ImGui::SetCursorPosY(std::max(ImGui::GetCursorPosY(), power_top_y));
  // Power.
  const float power_drawn_y = ImGui::GetCursorPosY();
  section("Power");
  ImGui::PushStyleColor(ImGuiCol_PlotHistogram, battery_colour(s.power.known ? s.power.state : 'E'));
  char label[64];
  std::snprintf(label, sizeof label, "%.2f V  %s", s.power.voltage_v, battery_state_name(s.power.state));
  ImGui::ProgressBar(float(s.power.known ? s.power.fraction : 0.0), ImVec2(-1, 0),
                     s.power.known ? label : "no battery telemetry");
  ImGui::PopStyleColor();
  mark(ui, "battery bar");
  ui.battery_in_view = ImGui::GetCurrentWindow()->InnerClipRect.Contains(
      ImRect(ImGui::GetItemRectMin(), ImGui::GetItemRectMax()));
  // The warning's line is kept when there is none: the section's height, the notice's room, stays put.
  if (s.power.warning)
    ImGui::TextColored(ImVec4(1, 0.5f, 0.2f, 1), s.power.state == 'E'
                                                     ? "BATTERY EMPTY: autonomous driving refused"
                                                     : "Battery low: recharge soon");
  else
    ImGui::Dummy(ImVec2(1, line_px));
  ui.power_block_px = ImGui::GetCursorPosY() - power_drawn_y;
  ImGui::TableNextColumn();
  // Pose tracking.
  section("Pose tracking (spline)");
  // Typed values apply on Enter (the step buttons at once), never keystroke by keystroke: a half-typed number
  // is no command. Esc leaves the field unchanged (and stops, like everywhere). What the controller refuses
  // (kTuningLimits) stays as it was, with a notice that names the range.
  const ImGuiInputTextFlags on_enter = ImGuiInputTextFlags_EnterReturnsTrue;
  TrackerTuning edited = ui.tuning;
  bool entered = false;
  ImGui::PushItemWidth(100);
  const bool beside = label_fits_beside("lateral target m");
  entered |= input_double("lateral target m", beside, &edited.lateral_target_m, 0.01, 0.1, "%.3f", on_enter);
  mark(ui, "lateral target");
  entered |= input_double("look-ahead m", beside, &edited.lookahead_m, 0.05, 0.2, "%.3f", on_enter);
  entered |= input_double("tension m", beside, &edited.tension_m, 0.05, 0.2, "%.3f", on_enter);
  if (entered && c.set_tuning(edited)) ui.tuning = edited;
  // The filter's σ grows with distance and turning without vision (pose_filter.h): say how long since a fix.
  ImGui::Text("sigma x %.1f mm", s.sigma_x_m * 1e3);  // two lines: both units fit at 1024 px
  ImGui::Text("sigma heading %.2f deg", s.sigma_heading_rad * kRadToDeg);
  // "Fresh" only with a fix less than a second old: with none seen by this window yet, it said "fresh" while
  // the camera had been down for 30 s (operator tryout).
  // From the engine's own record: the window samples snapshots and could miss the one frame taken (tryout:
  // "no vision fix seen yet" beside a pose the first frame had set).
  const double fix_age_s =
      s.last_taken_capture_us ? (double(s.now_us) - double(s.last_taken_capture_us)) * 1e-6 : INFINITY;
  const ImVec4 amber(1, 0.7f, 0.2f, 1);
  if (!s.pose_known) {
    text_wrapped_coloured(amber, "no fix yet: dead reckoning");
  } else if (!std::isfinite(fix_age_s)) {
    text_wrapped_coloured(amber, "no vision fix seen yet: sigma grows as it drives");
  } else if (fix_age_s > 1.0) {
    // "As it drives": standing, the filter's sigma stays (tryout: "sigma grows" beside a constant sigma).
    char text[64];
    std::snprintf(text, sizeof text, "no vision for %.0f s: sigma grows as it drives", fix_age_s);
    text_wrapped_coloured(amber, text);
  } else
    ImGui::TextUnformatted(s.spline_degenerate ? "spline looped: pure-pursuit fallback" : "vision fix fresh");
  // Motor controller.
  section("Motor controller");
  // As numbers, so that 12.5 is refused rather than read as 12 (ImGui's integer field stops at the point).
  double kc = ui.kc, ki = ui.ki;
  bool gains = ImGui::InputDouble("Kc", &kc, 1, 10, "%.0f", on_enter);
  mark(ui, "kc");
  gains |= ImGui::InputDouble("Ki", &ki, 1, 10, "%.0f", on_enter);
  ImGui::PopItemWidth();
  if (gains) {
    if (kc != std::floor(kc) || ki != std::floor(ki) || !(std::abs(kc) < 1e6) || !(std::abs(ki) < 1e6)) {
      c.refuse_gains_text(kc, ki);
    } else if (c.set_gains(int(kc), int(ki))) {
      ui.kc = int(kc);
      ui.ki = int(ki);
    }
  }
  text_wrapped_coloured(ImGui::GetStyle().Colors[ImGuiCol_TextDisabled], "Enter applies a typed value");
  // The engine's word, not the box's memory: ticking it only asks (and never starts motion by itself).
  ui.motors = s.motors_enabled;
  if (ImGui::Checkbox("motors enabled", &ui.motors)) c.set_motors_enabled(ui.motors);
  mark(ui, "motors");
  // The gains and the tick are what the board is told once it answers (the engine sends them at every
  // link-up); a board that never answered has neither (operator tryout: both looked applied).
  if (!s.board_answered)
    text_wrapped_coloured(ImVec4(1, 0.7f, 0.2f, 1),
                          "not yet on the board: it has never answered; sent when it does");
  if (s.telemetry && s.link != hal::LinkState::kUp)
    ImGui::Text("wheels: link %s\ncounts L %d R %d (last known)", hal::to_string(s.link),
                s.telemetry->left_counts, s.telemetry->right_counts);
  else if (s.telemetry) {
    char left[32], right[32];
    std::snprintf(left, sizeof left, "wheels L %+.2f", readout(s.telemetry->left_speed_mradps * 1e-3, 2));
    std::snprintf(right, sizeof right, "R %+.2f rad/s", readout(s.telemetry->right_speed_mradps * 1e-3, 2));
    text_pair(left, right);
    ImGui::Text("counts L %d R %d", s.telemetry->left_counts, s.telemetry->right_counts);
  } else
    ImGui::TextUnformatted("wheels: no telemetry");
  ImGui::EndTable();
}

// The status bar: short fields in a fixed order; a field that would not fit whole is left out rather than cut
// (at 1024 px the camera's long name goes first; its state stays), so a unit is never cut off.
void draw_status_bar(ConsoleUi& ui, const EngineSnapshot& s, ConsoleSession& session) {
  // A STOP that is always in view: where the Controls panel's is scrolled or cut away, the bar's first field.
  if (!ui.stop_in_view) {
    ImGui::PushStyleVar(ImGuiStyleVar_FramePadding, ImVec2(6, 1));
    stop_button(ui, session.controller, "status stop", "STOP (Esc, Space)", ImVec2(0, 0));
    ImGui::PopStyleVar();
    ImGui::SameLine();
  } else if (const auto gone = ui.layout.find("status stop"); gone != ui.layout.end()) {
    remember_moved_stop(gone->second);  // went as the panel's came into view: it still stops for a moment
    ui.layout.erase(gone);
  }
  std::time_t t = std::time(nullptr);
  char clock[16];
  std::strftime(clock, sizeof clock, "%H:%M:%S", std::localtime(&t));
  const ImVec4 good(0.4f, 1, 0.4f, 1), bad(1, 0.4f, 0.3f, 1), plain(0.9f, 0.9f, 0.9f, 1);
  // Fields that do not fit are left out whole, never cut: first the optional ones (kExtra), then the counts
  // and the clock (kCount); the board, the camera and the battery always stay (review: at 640 px the battery
  // ran past the edge, and "link" was not drawn at all).
  enum Drop { kNever = 0, kCount = 1, kExtra = 2 };
  struct Field {
    std::string text;
    ImVec4 colour;
    Drop drop;
    std::string why = {};  // a tooltip: why the board's link is down, or what the camera reported
    // The notice: cut to the room left (at least kNoticeMinPx), whole in the tooltip.
    bool cut_to_room = false;
  };
  // Enough to say that something happened, whole in the tooltip: at 640 px the bar has about 150 px left.
  const float kNoticeMinPx = ImGui::CalcTextSize("9 s ago: Start...").x;
  std::vector<Field> fields;
  fields.push_back({clock, plain, kCount});
  if (std::isfinite(ui.cursor_world.x)) {
    char cursor[64];
    std::snprintf(cursor, sizeof cursor, "cursor x %+.2f m  y %.2f m", readout(ui.cursor_world.x, 2),
                  readout(ui.cursor_world.y, 2));
    fields.push_back({cursor, plain, kExtra});
  }
  const hal::LinkState link = s.link;
  // A board that never answered has no link to lose (operator tryout: "LINK LOST" for a port that was never
  // there, as if it had been up once).
  fields.push_back({std::string("board ") +
                        (link == hal::LinkState::kSilent ? (s.board_answered ? "LINK LOST" : "NO ANSWER")
                                                         : hal::to_string(link)) +
                        (session.robot.sim ? " (sim)" : ""),
                    link == hal::LinkState::kUp ? good : bad, kNever, s.link_fault});
  const bool camera_down = !camera_live(s);
  fields.push_back(
      {camera_down ? (s.camera_fault.empty() ? "camera: NO FRAMES" : "CAMERA DOWN") : "camera up",
       camera_down ? bad : good, kNever, s.camera_fault});
  if (!camera_down && !s.camera_name.empty())
    fields.push_back({s.camera_name.substr(0, s.camera_name.find(',')), plain, kExtra});
  const double ok_fraction = s.frames ? double(s.frames_ok) / s.frames : 0.0;
  char vision[96];
  // Answered by the estimator, and of those taken by the filter when fewer (tryout: "vision 100% of 20" while
  // the filter's gate refused 19 of them).
  const int n = std::snprintf(vision, sizeof vision, "vision %.0f%% of %llu", 100 * ok_fraction,
                              static_cast<unsigned long long>(s.frames));
  if (s.frames_taken < s.frames_ok && n > 0 && n < int(sizeof vision))
    std::snprintf(vision + n, sizeof vision - n, ", %llu taken",
                  static_cast<unsigned long long>(s.frames_taken));
  fields.push_back({vision, plain, kCount});
  // The battery where the Power section is scrolled away (at 1280 × 600, operator tryout).
  if (!ui.battery_in_view) {
    char battery[64] = "battery: no telemetry";
    if (s.power.known)
      std::snprintf(battery, sizeof battery, "battery %.1f V %s", s.power.voltage_v,
                    battery_state_name(s.power.state));
    fields.push_back({battery, s.power.known ? battery_colour(s.power.state) : bad, kNever});
  }
  // The motor link's, not the camera's (operator tryout: beside the vision count it read as bad images).
  // Garbled frames only: a board's unchecked frames until it takes <K1> again (after its reset) are none
  // (integrator tryout: "90 bad frames" after a normal restart).
  // Nothing received, nothing to count: "0 bad frames" beside board NO ANSWER read as a clean link (operator
  // tryout, a port with no device).
  fields.push_back(
      {s.link_stats.frames_received == 0 && s.link_stats.frames_malformed == 0
           ? std::string("link: no frames yet")
           : "link: " + std::to_string(s.link_stats.frames_malformed - s.link_stats.frames_unchecked) +
                 " bad frames",
       plain, kCount});
  fields.push_back({session.usb_status.rfind("USB ", 0) == 0 ? session.usb_status : "no USB", plain, kExtra});
  // The notice where the panel's is scrolled or cut away (review: at 640 × 480 a refusal, "Start not taken",
  // could not be seen anywhere): last, cut to the room, whole in its tooltip. It goes before the board, the
  // camera and the battery do, but after the counts.
  // A notice of the last 30 s only: past that it is history (the panel and the log keep it), and the counts
  // have their room back.
  if (!ui.notice_in_view && !ui.notice.empty() && s.now_us * 1e-6 - ui.notice_t_s < 30) {
    char age[32];
    std::snprintf(age, sizeof age, "%.0f s ago: ", std::max(0.0, s.now_us * 1e-6 - ui.notice_t_s));
    // Without the "autonomous: " every engine notice begins with: the room is short ("started", "Start
    // refused: ...").
    const std::string shown =
        ui.notice.rfind("autonomous: ", 0) == 0 ? ui.notice.substr(std::strlen("autonomous: ")) : ui.notice;
    fields.push_back(
        {age + shown, notice_is_refusal(ui.notice) ? bad : plain, kCount, age + ui.notice, true});
  }
  // Each field with the gap before it; the first has none.
  const float gap = ImGui::CalcTextSize("   ").x;
  const auto width_of = [&](const Field& f) {
    const float text_px = ImGui::CalcTextSize(f.text.c_str()).x;
    return (f.cut_to_room ? std::min(text_px, kNoticeMinPx) : text_px) + gap;
  };
  float width = -gap;
  for (const Field& f : fields)
    width += width_of(f);
  const float room = ImGui::GetContentRegionAvail().x;
  // Within a level, the one field whose going makes the rest fit, the narrowest such (review: at 640 × 520
  // the clock and the vision count both went where the vision count alone made room); else the first, and
  // again, the notice last of its level.
  for (const Drop level : {kExtra, kCount})
    while (width > room) {
      auto drop = fields.end();
      for (auto f = fields.begin(); f != fields.end(); ++f)
        if (f->drop == level && !f->cut_to_room && width - width_of(*f) <= room &&
            (drop == fields.end() || width_of(*f) < width_of(*drop)))
          drop = f;
      if (drop == fields.end())
        drop = std::find_if(fields.begin(), fields.end(),
                            [&](const Field& f) { return f.drop == level && !f.cut_to_room; });
      if (drop == fields.end())
        drop = std::find_if(fields.begin(), fields.end(), [&](const Field& f) { return f.drop == level; });
      if (drop == fields.end()) break;
      width -= width_of(*drop);
      fields.erase(drop);
    }
  ui.layout.erase("status battery");  // drawn again below, or gone
  ui.layout.erase("status notice");
  bool first = true;
  for (const Field& f : fields) {
    if (!first) ImGui::SameLine(0, gap);
    first = false;
    if (f.cut_to_room) {
      // Cut at a character to what is left of the bar, "..." at the cut: the font measures it in one pass and
      // stops at a whole UTF-8 character ("°", "×").
      const float left_px = ImGui::GetContentRegionAvail().x;
      std::string text = f.text;
      if (ImGui::CalcTextSize(text.c_str()).x > left_px) {
        const char* cut = text.c_str();
        ImGui::GetFont()->CalcTextSizeA(ImGui::GetFontSize(), left_px - ImGui::CalcTextSize("...").x, 0.0f,
                                        text.c_str(), nullptr, &cut);
        text = text.substr(0, std::size_t(cut - text.c_str())) + "...";
      }
      ImGui::TextColored(f.colour, "%s", text.c_str());
      mark(ui, "status notice");
    } else {
      ImGui::TextColored(f.colour, "%s", f.text.c_str());
    }
    if (f.text.rfind("battery", 0) == 0) mark(ui, "status battery");
    // The notice shows only the latest events: the board's reason can be hidden by the camera's (integrator
    // tryout: with both missing, the window never said why the link was down).
    if (!f.why.empty() && ImGui::IsItemHovered()) wrapped_tooltip(f.why);
  }
}

}  // namespace

int run_console_window(ConsoleSession& session) {
  glfwSetErrorCallback(
      [](int code, const char* text) { std::fprintf(stderr, "aumer console: GLFW %d: %s\n", code, text); });
  if (!glfwInit()) {
    std::fprintf(stderr, "aumer console: no display could be opened; use --headless\n");
    return 1;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 0);
  // 1280 × 800, or the whole screen when it is smaller (1024 × 768 over a remote desktop).
  int width = 1280, height = 800;
  if (GLFWmonitor* monitor = glfwGetPrimaryMonitor()) {
    int x, y, w, h;
    glfwGetMonitorWorkarea(monitor, &x, &y, &w, &h);
    if (w > 0 && h > 0) {
      width = std::min(width, w);
      height = std::min(height, h);
    }
  }
  GLFWwindow* window = glfwCreateWindow(width, height, "aumer console", nullptr, nullptr);
  if (!window) {
    glfwTerminate();
    std::fprintf(stderr, "aumer console: cannot create an OpenGL 3 window; use --headless\n");
    return 1;
  }
  // No smaller than the layout was made for (1024 × 720), or than the screen when it is smaller: at 300 × 200
  // the Controls and the STOP button were gone, at 800 × 600 their labels cut (operator tryout). Esc and
  // Space stop at any size.
  glfwSetWindowSizeLimits(window, std::min(1024, width), std::min(720, height), GLFW_DONT_CARE,
                          GLFW_DONT_CARE);
  glfwMakeContextCurrent(window);
  watch_display_loss(request_console_stop);  // the X server going away is a quit, not exit(1) mid-drive
  glfwSwapInterval(0);                       // pacing is ours: vsync does nothing under a software renderer
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // a fixed dashboard: nothing to remember
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, false);
  ImGui_ImplOpenGL3_Init("#version 130");
  // Our callbacks forward to ImGui's, then feed the drive lease.
  glfwSetKeyCallback(window, on_key);
  glfwSetWindowFocusCallback(window, on_focus);
  glfwSetMouseButtonCallback(window, on_mouse_button);
  glfwSetScrollCallback(window, on_scroll);
  glfwSetCursorPosCallback(window, on_cursor_pos);
  glfwSetCharCallback(window, on_char);
  glfwSetCursorEnterCallback(window, ImGui_ImplGlfw_CursorEnterCallback);

  ConsoleUi ui;
  {
    const EngineSnapshot s = session.runner.snapshot();
    ui.tuning = s.tuning;
    ui.kc = s.kc;
    ui.ki = s.ki;
  }
  g_session = &session;
  g_ui = &ui;
  const std::uint64_t begin_us = now_us();
  double last_draw_s = -1, last_layout_s = -1;
  std::uint64_t last_steps_drawn = 0;
  const char* layout_path = std::getenv("AUMER_CONSOLE_LAYOUT");  // where a test finds the widgets
  while (!glfwWindowShouldClose(window) && !console_stop_requested()) {
    // Wake at 30 Hz while driving and for half a second after input, otherwise every 250 ms or on input.
    const EngineSnapshot s = session.runner.snapshot();
    const bool moving =
        std::abs(s.cmd_v_mps) > 1e-3 || std::abs(s.cmd_omega_radps) > 1e-3 || s.mode == control::Mode::kAuto;
    // Input still queued for ImGui counts as recent: it is handed over a frame at a time.
    const bool recent_input = now_us() < g_last_input_us + 500'000 || !g_trickle.empty();
    glfwWaitEventsTimeout(moving || recent_input ? 1.0 / 30 : 0.25);
    // The display gone inside the wait: nothing more of this frame (Xlib's replies on a dead display are
    // never filled, and a swap on it is Mesa's to survive, review).
    if (display_lost()) break;
    const std::uint64_t t_us = now_us();
    const double t_s = (t_us - begin_us) * 1e-6;
    if (session.options.duration_s > 0 && t_s >= session.options.duration_s) break;
    // Gamepad (GLFW's gamepad mapping): left stick, LB as the dead-man button.
    GamepadSample pad;
    GLFWgamepadstate state;
    if (glfwJoystickIsGamepad(GLFW_JOYSTICK_1) && glfwGetGamepadState(GLFW_JOYSTICK_1, &state)) {
      pad.connected = true;
      pad.enable_held = state.buttons[GLFW_GAMEPAD_BUTTON_LEFT_BUMPER] == GLFW_PRESS;
      pad.forward = -state.axes[GLFW_GAMEPAD_AXIS_LEFT_Y];
      pad.turn = -state.axes[GLFW_GAMEPAD_AXIS_LEFT_X];
      // B (circle) is the gamepad's Stop: on its press, whatever the window is doing.
      const bool stop_down = state.buttons[GLFW_GAMEPAD_BUTTON_B] == GLFW_PRESS;
      if (stop_down != g_stop_pad_down) {  // held, it refuses Start; pressed, it stops
        g_stop_pad_down = stop_down;
        tell_stop_held();
        if (stop_down) operator_stop(session.controller);
      }
    } else if (g_stop_pad_down) {
      // Unplugged with B down (review): its Stop is no longer held, or every drive input stayed latched.
      g_stop_pad_down = false;
      tell_stop_held();
    }
    session.controller.gamepad(pad, t_us);
    // While focused, GLFW knows which arrows are held: that renews the lease between X's auto-repeats (the
    // first comes 660 ms after the press, later than the 0.5 s lease).
    // Arrows ignored since the focus came are given back once the keyboard says they are up (GLFW, which
    // never saw their press, may not report the release).
    if (session.controller.lease().any_blocked()) {
      bool down[4] = {false, false, false, false};
      // Without X's keymap (another window system), GLFW's own key state, which a release updates: a key
      // blocked by a Stop must be freed by letting it go there too.
      if (!arrows_physically_down(window, down))
        for (int k = 0; k < 4; ++k)
          down[k] = glfwGetKey(window, std::array{GLFW_KEY_UP, GLFW_KEY_DOWN, GLFW_KEY_LEFT,
                                                  GLFW_KEY_RIGHT}[k]) == GLFW_PRESS;
      session.controller.lease().keys_physically_down(down, t_us);
    }
    if (glfwGetWindowAttrib(window, GLFW_FOCUSED)) {
      const bool held[4] = {
          glfwGetKey(window, GLFW_KEY_UP) == GLFW_PRESS, glfwGetKey(window, GLFW_KEY_DOWN) == GLFW_PRESS,
          glfwGetKey(window, GLFW_KEY_LEFT) == GLFW_PRESS, glfwGetKey(window, GLFW_KEY_RIGHT) == GLFW_PRESS};
      session.controller.keys_held(held, t_us);
    }
    // Straight from one field to the next (Tab) is a new field for the controller too: its notice is said
    // again.
    const ImGuiID text_field = text_field_with_keyboard();
    if (text_field != ui.text_field && ui.text_field != 0) session.controller.text_focus(false);
    ui.text_field = text_field;
    session.controller.text_focus(text_field != 0);
    // x11vnc turns auto-repeat off while a viewer is connected: asked once a second, for the notice of an
    // arrow cut for want of key events (a round trip to the server, so not every frame).
    if (t_us >= ui.auto_repeat_polled_us + 1000000) {
      ui.auto_repeat_polled_us = t_us;
      session.controller.keyboard_auto_repeat(keyboard_auto_repeat());
    }
    session.controller.update(t_us);
    for (const hal::UsbEvent& event : session.usb.poll(t_us)) {
      const std::string text = "USB " + session.controller.usb_event(event, session.config);
      session.runner.post([text](Engine& e) { e.operator_notice(text); });
    }
    for (const EngineEvent& event : session.runner.events_since(ui.events_seen)) {
      // Start refused, autonomous stopped, gains set: the engine's own word (joined_notice); the tooltip and
      // the log hold them whole.
      const double event_s = event.t_us * 1e-6;
      ui.notice = joined_notice(ui.notice, ui.notice_t_s, event.text, event_s);
      ui.notice_t_s = event_s;
    }
    // At most 30 frames a second.
    if (t_s - last_draw_s < 1.0 / 30 - 1e-3) continue;
    if (!moving && !recent_input && s.steps == last_steps_drawn) continue;
    last_draw_s = t_s;
    last_steps_drawn = s.steps;
    upload_video(ui, s, session.config);
    record_history(ui, s, session);

    feed_imgui(window);
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    const bool press_positioned = g_press_position.has_value();
    if (g_press_position) ImGui::GetIO().MousePos = *std::exchange(g_press_position, std::nullopt);
    g_left_physically_down = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    for (int b = 0; b < ImGuiMouseButton_COUNT; ++b) {  // the buttons as handed over (g_button_handed_down)
      ImGui::GetIO().MouseDown[b] = std::exchange(g_button_handed_press[b], false) ||
                                    (g_button_handed_down[b] && glfwGetMouseButton(window, b) == GLFW_PRESS);
    }
    // The left button's release, at the frame ImGui first sees it: where it was let go.
    const bool left_down = ImGui::GetIO().MouseDown[ImGuiMouseButton_Left];
    if (g_imgui_left_down && !left_down && !g_left_release_positions.empty()) {
      if (!press_positioned) ImGui::GetIO().MousePos = g_left_release_positions.front();
      g_left_release_positions.pop_front();
    }
    g_imgui_left_down = left_down;
    // Nothing held or queued: no release is still to come (a press ImGui never saw, as focus went).
    if (!left_down && !g_left_physically_down && g_trickle.empty()) g_left_release_positions.clear();
    ImGui::NewFrame();
    if (g_drop_text_field) {  // the field's edit is discarded: it applies only on Enter
      ImGui::ClearActiveID();
      g_drop_text_field = false;
    }
    const ImVec2 display = ImGui::GetIO().DisplaySize;
    const float status_h = 26, pad_px = 6;
    // Half the width, up to 960 px: on a large screen the video grows too (it stayed 640 px wide at 2560 ×
    // 1440 while the map took the rest, operator tryout).
    const float left_w = std::clamp(display.x * 0.5f, 360.0f, 960.0f);
    const float right_w = display.x - left_w - 3 * pad_px;
    const float body_h = display.y - status_h - 2 * pad_px;
    const ImGuiWindowFlags fixed = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                   ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings;
    // Left: video, then plots.
    ImGui::SetNextWindowPos(ImVec2(pad_px, pad_px));
    ImGui::SetNextWindowSize(ImVec2(left_w, body_h));
    ImGui::Begin("Video", nullptr, fixed);
    const float video_w = std::min(left_w - 16, (body_h - 330) * 4.0f / 3.0f);
    draw_video(ui, s, video_w);
    ImGui::Separator();
    const float plot_w = (left_w - 30) / 2,
                plot_h = std::max(
                    36.0f,
                    (ImGui::GetContentRegionAvail().y - 4 * ImGui::GetTextLineHeightWithSpacing() - 12) / 2);
    const double now_s = s.now_us * 1e-6;
    ImGui::BeginGroup();
    const char* no_pose = s.pose_known ? "no data" : "no fix yet";
    plot("heading", ui.heading_deg, nullptr, nullptr, ImVec2(plot_w, plot_h), now_s, "deg", 2.0f, "%+.1f",
         no_pose);
    plot("lateral error (2-sigma band)", ui.lateral_error_m, nullptr, &ui.sigma_x_m, ImVec2(plot_w, plot_h),
         now_s, "m", 0.05f, "%+.3f", no_pose);
    ImGui::EndGroup();
    // At a fixed column, not after the group: a header wider than its plot pushed the right column off the
    // window ("now" cut off at 1024 px).
    ImGui::SameLine(ImGui::GetStyle().WindowPadding.x + plot_w + 14);
    ImGui::BeginGroup();
    plot("wheels L/R", ui.left_radps, &ui.right_radps, nullptr, ImVec2(plot_w, plot_h), now_s, "rad/s", 1.0f,
         "%+.2f");
    plot("battery", ui.battery_v, nullptr, nullptr, ImVec2(plot_w, plot_h), now_s, "V", 0.5f, "%.2f");
    ImGui::EndGroup();
    ImGui::End();
    // Right: map on top, the controls below.
    const float controls_h = std::min(410.0f, body_h * 0.56f);
    ImGui::SetNextWindowPos(ImVec2(2 * pad_px + left_w, pad_px));
    ImGui::SetNextWindowSize(ImVec2(right_w, body_h - controls_h - pad_px));
    ImGui::Begin("Map", nullptr, fixed);
    ImGui::Checkbox("follow", &ui.map.follow);
    ImGui::SameLine();
    const std::string pose =
        pose_readout(s.pose_known, s.pose.x_m, s.pose.y_m, s.pose.heading_rad * kRadToDeg);
    if (s.pose_known && !pose_stale(s))
      ImGui::TextUnformatted(pose.c_str());
    else  // no fix, or a pose held without odometry or vision: amber, as a warning
      ImGui::TextColored(ImVec4(1, 0.7f, 0.2f, 1), "%s%s", pose_stale(s) ? "held: " : "", pose.c_str());
    draw_map(ui, s, session, ImGui::GetContentRegionAvail());
    ImGui::End();
    ImGui::SetNextWindowPos(ImVec2(2 * pad_px + left_w, body_h - controls_h + pad_px));
    ImGui::SetNextWindowSize(ImVec2(right_w, controls_h));
    ImGui::Begin("Controls", nullptr, fixed);
    draw_controls(ui, s, session);
    ImGui::End();
    ImGui::SetNextWindowPos(ImVec2(0, display.y - status_h));
    ImGui::SetNextWindowSize(ImVec2(display.x, status_h));
    ImGui::Begin("Status", nullptr, fixed | ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoScrollbar);
    draw_status_bar(ui, s, session);
    ImGui::End();
    end_stop_buttons_frame();

    ImGui::Render();
    if (layout_path && t_s - last_layout_s >= 0.5) {
      write_layout(ui, layout_path);
      last_layout_s = t_s;
    }
    int fb_w, fb_h;
    glfwGetFramebufferSize(window, &fb_w, &fb_h);
    glViewport(0, 0, fb_w, fb_h);
    glClearColor(0.08f, 0.09f, 0.1f, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    glfwSwapBuffers(window);
  }
  session.controller.focus_lost();
  session.controller.update(now_us());
  g_session = nullptr;
  g_ui = nullptr;
  if (display_lost()) {
    // Nothing more to a dead display: the window, its GL context and ImGui's backends are left to the
    // process's end (their teardown talks to the server).
    session.window_failure = "the connection to the X display was lost; the console quit as for SIGTERM";
    return 1;
  }
  if (ui.video_texture) glDeleteTextures(1, &ui.video_texture);
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return 0;
}

}  // namespace aumer::app

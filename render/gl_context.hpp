// OpenGL contexts: headless (EGL surfaceless, no display server) for render,
// tests and benchmarks; a GLFW window for live. The thread that creates a
// context is the only one that may use it.
#pragma once

#include <memory>
#include <string>
#include <vector>

struct GLFWwindow;
struct GLFWmonitor;

namespace cubism::render {

class GuiLayer;

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual void make_current() = 0;
  // "OpenGL 4.5 (Core Profile) Mesa 22.3.6, llvmpipe ..." for logs and stats.
  std::string describe() const;
};

// What the current context can make: the longest side of a texture and of a
// renderbuffer, and the most layers of a texture array.
struct GlLimits {
  int max_texture_size = 0;
  int max_renderbuffer_size = 0;
  int max_array_texture_layers = 0;
};
GlLimits query_gl_limits();

// The current context's pending errors, cleared: "" when there were none,
// else the first one's name ("GL_OUT_OF_MEMORY"). Called after the calls
// that make storage (glTexStorage*, framebuffers), whose failure would
// otherwise draw black.
std::string take_gl_error();

// EGL on the surfaceless platform (Mesa), else on the first EGL device
// (vendor drivers). Returns nullptr and sets `error` if neither gives a core
// 3.3+ context.
std::unique_ptr<GlContext> make_headless_context(std::string& error);

// The monitors a window could go fullscreen on ("NAME WxH@HZ", primary first);
// `error` says why none can be listed (no display).
std::vector<std::string> list_monitors(std::string& error);

struct WindowOptions {
  int width = 1280;
  int height = 720;
  bool fullscreen = false;
  // Fullscreen on this monitor: an index (`cubism devices` lists them) or
  // part of its name; empty: the primary. Remembered by name: unplugged,
  // the window goes windowed; plugged in again, it goes back.
  std::string monitor;
  bool vsync = true;
  std::string title = "Cubism";
  // Dear ImGui in this window (messages, the panel). False: the picture
  // only (the output while the panel has a window of its own). One window
  // at a time holds ImGui.
  bool gui = true;
  // A second window sharing this one's objects (textures, buffers,
  // programs: not framebuffers or vertex arrays), on the same thread.
  class WindowContext* share_with = nullptr;
  // Where a window (not fullscreen) opens, screen pixels; below 0: where the system puts it.
  int x = -1, y = -1;
};

// Where the performer's panel goes (`--control-monitor`).
struct ControlScreen {
  enum class Kind { overlay, window, monitor };
  Kind kind = Kind::overlay;  // overlay: over the picture in the output window
  std::string monitor;        // Kind::monitor: fullscreen there (an index or a name, as --monitor)
  std::string note;           // why a monitor asked for became the overlay ("" when it did not)
};
// `wanted` "" (the overlay), "window" (a window beside the output, on the
// same monitor) or a monitor as --monitor names one. A monitor that is
// there but is the output's (or the only one) keeps the overlay, with a
// note; one that is not there is bad input: `error` says so.
ControlScreen choose_control_screen(const std::string& wanted, const std::string& output_monitor, std::string& error);

// A GLFW window with a Dear ImGui layer (messages, the control panel). Keys pressed
// since the last poll() are collected as GLFW key codes, | shift_bit when
// shift was held.
class WindowContext final : public GlContext {
 public:
  // Returns nullptr and sets `error` when no window can be had; `bad_input`
  // says whether that is what was asked for (a --monitor that is not there)
  // rather than the display failing.
  static constexpr int shift_bit = 1 << 16;
  static std::unique_ptr<WindowContext> open(const WindowOptions& options, std::string& error, bool& bad_input);
  static std::unique_ptr<WindowContext> open(const WindowOptions& options, std::string& error) {
    bool bad_input = false;
    return open(options, error, bad_input);
  }
  ~WindowContext() override;

  void make_current() override;
  // The events of every window (GLFW polls them all); this window's keys
  // since its last poll. A key is not the performer's while a Dear ImGui
  // item (a text field, a dragged slider) has it.
  void poll();
  bool should_close() const;
  void request_close();
  const std::vector<int>& keys_pressed() const { return keys_; }
  void framebuffer_size(int& width, int& height) const;
  // The refresh rate of the monitor the window is on (fullscreen) or of the
  // primary monitor, in Hz; 0 when the display does not say.
  double refresh_rate() const;

  // Between the frame's blit and end_frame(): Dear ImGui may be drawn.
  void begin_gui();
  // Renders what ImGui drew over the window, then swaps. The GUI is cached
  // while what it draws is unchanged (GuiLayer), unless `live_images`: its
  // images (previews) change every frame, and it is drawn straight over the
  // window, one pass.
  void end_frame(bool live_images = false);
  bool has_gui() const { return imgui_ready_; }
  // Dear ImGui in a window opened without it (gui false): the panel comes
  // back over the picture when the performer's screen closes. False while
  // another window holds ImGui (close that one first).
  bool start_gui();
  // The monitor it went fullscreen on was unplugged: it went windowed (and
  // goes back when that monitor comes again). The output shows on; the
  // performer's screen gives its panel back to the output (app/live_desk).
  bool monitor_lost() const { return monitor_lost_; }
  // The window's position and size on the screen (placing a second beside it).
  void frame_on_screen(int& x, int& y, int& width, int& height) const;

  // Tests: input as GLFW delivers it, through Dear ImGui's callbacks and
  // the window's. The pointer moves to (x, y), window pixels, and clicks
  // when `click`; a key press carries the character it types (0: none).
  // Dear ImGui sees a key down only if a frame passes before its release.
  void feed_pointer(double x, double y, bool click);
  void feed_key_press(int key, unsigned codepoint, bool shift = false);
  // From the next frame on Dear ImGui reads the pointer at (x, y), window
  // pixels, the left button held while `down`: a drag over frames (GLFW's
  // own button state would release a fed click after one frame).
  void feed_mouse(float x, float y, bool down);
  void feed_key_release(int key);
  // Switches between the window and fullscreen on the monitor it was opened for.
  void set_fullscreen(bool fullscreen);
  bool fullscreen() const { return fullscreen_; }
  // Fullscreen hides the mouse cursor (a projector shows none) unless it is
  // wanted: while a panel over the picture is up. In a window it shows.
  void want_cursor(bool wanted);
  // What GLFW says of the cursor now (hidden: not drawn over the window).
  bool cursor_hidden() const;

 private:
  WindowContext() = default;
  static void on_key(GLFWwindow* window, int key, int scancode, int action, int mods);

  GLFWwindow* window_ = nullptr;
  WindowContext* shares_ = nullptr;  // the window whose objects this one shares (current again when it closes)
  std::vector<int> keys_;
  std::vector<int> pending_keys_;
  bool imgui_ready_ = false;
  std::unique_ptr<GuiLayer> gui_layer_;
  bool fullscreen_ = false;
  bool cursor_wanted_ = false;
  void update_cursor();
  std::string monitor_;       // as asked for (index or name)
  std::string monitor_name_;  // the name of the monitor it went fullscreen on
  bool monitor_lost_ = false; // that monitor was unplugged while fullscreen
  static void on_monitor(GLFWmonitor* monitor, int event);
  static void watch_monitors();
  bool fed_mouse_ = false, fed_down_ = false;
  float fed_x_ = 0.0f, fed_y_ = 0.0f;
  int windowed_x_ = 64, windowed_y_ = 64, windowed_width_ = 1280, windowed_height_ = 720;
};

}  // namespace cubism::render

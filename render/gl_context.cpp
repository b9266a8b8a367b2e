// Headless EGL contexts and the GLFW window.
#include "render/gl_context.hpp"

#include <algorithm>
#include <charconv>
#include <cstring>

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include "render/gui_layer.hpp"

#include "render/gl.hpp"

namespace cubism::render {

std::string GlContext::describe() const {
  auto text = [](GLenum name) {
    const auto* s = reinterpret_cast<const char*>(glGetString(name));
    return std::string(s ? s : "?");
  };
  return "OpenGL " + text(GL_VERSION) + ", " + text(GL_RENDERER);
}

namespace {

int g_windows_open = 0;  // GLFW ends with the last window

class EglContext final : public GlContext {
 public:
  EglContext(EGLDisplay display, EGLContext context) : display_(display), context_(context) {}
  ~EglContext() override {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    eglTerminate(display_);
  }
  void make_current() override { eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_); }

 private:
  EGLDisplay display_;
  EGLContext context_;
};

// Creates a core context of the highest version in {4.5, 3.3} on `display`.
EGLContext create_core_context(EGLDisplay display) {
  if (!eglBindAPI(EGL_OPENGL_API)) return EGL_NO_CONTEXT;
  const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint count = 0;
  const bool no_config = std::strstr(eglQueryString(display, EGL_EXTENSIONS), "EGL_KHR_no_config_context");
  if (!eglChooseConfig(display, config_attributes, &config, 1, &count) || count == 0) {
    if (!no_config) return EGL_NO_CONTEXT;
    config = EGL_NO_CONFIG_KHR;
  }
  for (const auto& [major, minor] : {std::pair{4, 5}, std::pair{3, 3}}) {
    const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, major, EGL_CONTEXT_MINOR_VERSION, minor,
                                 EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, attributes);
    if (context != EGL_NO_CONTEXT) return context;
  }
  return EGL_NO_CONTEXT;
}

std::unique_ptr<GlContext> try_display(EGLDisplay display) {
  if (display == EGL_NO_DISPLAY) return nullptr;
  if (!eglInitialize(display, nullptr, nullptr)) return nullptr;
  EGLContext context = create_core_context(display);
  if (context == EGL_NO_CONTEXT || !eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
    if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
    eglTerminate(display);
    return nullptr;
  }
  return std::make_unique<EglContext>(display, context);
}

}  // namespace

GlLimits query_gl_limits() {
  GlLimits limits;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &limits.max_texture_size);
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &limits.max_renderbuffer_size);
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &limits.max_array_texture_layers);
  return limits;
}

std::string take_gl_error() {
  std::string first;
  // Bounded: a context that is lost reports GL_CONTEXT_LOST on every call.
  for (int i = 0; i < 16; ++i) {
    const GLenum error = glGetError();
    if (error == GL_NO_ERROR) break;
    if (!first.empty()) continue;
    switch (error) {
      case GL_INVALID_ENUM: first = "GL_INVALID_ENUM"; break;
      case GL_INVALID_VALUE: first = "GL_INVALID_VALUE"; break;
      case GL_INVALID_OPERATION: first = "GL_INVALID_OPERATION"; break;
      case GL_INVALID_FRAMEBUFFER_OPERATION: first = "GL_INVALID_FRAMEBUFFER_OPERATION"; break;
      case GL_OUT_OF_MEMORY: first = "GL_OUT_OF_MEMORY"; break;
      default: first = "GL error " + std::to_string(error); break;
    }
  }
  return first;
}

std::unique_ptr<GlContext> make_headless_context(std::string& error) {
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_platform_display) {
    error = "EGL has no eglGetPlatformDisplayEXT: headless OpenGL is unavailable";
    return nullptr;
  }
  if (auto context = try_display(get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr)))
    return context;
  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  if (query_devices) {
    EGLDeviceEXT devices[8];
    EGLint count = 0;
    if (query_devices(8, devices, &count))
      for (EGLint i = 0; i < count; ++i)
        if (auto context = try_display(get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr)))
          return context;
  }
  error = "no headless OpenGL 3.3+ core context (EGL surfaceless and EGL devices both failed)";
  return nullptr;
}

std::vector<std::string> list_monitors(std::string& error) {
  std::vector<std::string> names;
  if (!glfwInit()) {
    const char* description = nullptr;
    glfwGetError(&description);
    error = std::string("no display (") + (description ? description : "GLFW failed to start") + ")";
    return names;
  }
  int count = 0;
  GLFWmonitor** monitors = glfwGetMonitors(&count);
  for (int i = 0; i < count; ++i) {
    const GLFWvidmode* mode = glfwGetVideoMode(monitors[i]);
    const char* name = glfwGetMonitorName(monitors[i]);
    std::string line = std::to_string(i);
    line += ": ";
    line += name ? name : "?";
    if (mode) {
      line += ' ';
      line += std::to_string(mode->width) + "x" + std::to_string(mode->height) + "@" + std::to_string(mode->refreshRate);
    }
    names.push_back(line);
  }
  if (g_windows_open == 0) glfwTerminate();
  return names;
}

namespace {

// The monitor `wanted` names: an index, or a name (exactly, else the first
// that contains it: DP-1 is not DP-1-1); empty: the primary.
GLFWmonitor* find_monitor(const std::string& wanted, std::string& error, const char* option = "--monitor") {
  int count = 0;
  GLFWmonitor** monitors = glfwGetMonitors(&count);
  if (wanted.empty()) return glfwGetPrimaryMonitor();
  int index = -1;
  const auto [end, ec] = std::from_chars(wanted.data(), wanted.data() + wanted.size(), index);
  const bool by_index = ec == std::errc() && end == wanted.data() + wanted.size();
  if (by_index && index >= 0 && index < count) return monitors[index];
  std::string known;
  GLFWmonitor* partial = nullptr;
  for (int i = 0; i < count; ++i) {
    const char* name = glfwGetMonitorName(monitors[i]);
    const std::string n = name ? name : "";
    if (!by_index && n == wanted) return monitors[i];
    if (!by_index && !partial && n.find(wanted) != std::string::npos) partial = monitors[i];
    known += (known.empty() ? "" : ", ") + std::to_string(i) + ": " + n;
  }
  if (partial) return partial;
  error = std::string(option) + " " + wanted + ": no such monitor (there " + (count == 1 ? "is " : "are ") +
          (known.empty() ? std::string("none") : known) + ")";
  return nullptr;
}

// The open windows, for GLFW's monitor callback (it has no user pointer):
// the output and the performer's screen, each reacting to its own monitor.
constexpr int kMaxWindows = 8;
WindowContext* g_windows[kMaxWindows] = {};

}  // namespace

ControlScreen choose_control_screen(const std::string& wanted, const std::string& output_monitor, std::string& error) {
  ControlScreen screen;
  if (wanted.empty()) return screen;
  if (wanted == "window") {
    screen.kind = ControlScreen::Kind::window;
    return screen;
  }
  const bool started = g_windows_open > 0 || glfwInit();
  if (!started) {
    error = "--control-monitor " + wanted + ": no display to find it on";
    return screen;
  }
  GLFWmonitor* control = find_monitor(wanted, error, "--control-monitor");
  int count = 0;
  glfwGetMonitors(&count);
  std::string ignored;
  GLFWmonitor* output = find_monitor(output_monitor, ignored);
  if (control && (count < 2 || control == output)) {
    screen.note = "--control-monitor " + wanted + ": " +
                  (count < 2 ? std::string("one monitor only") : std::string("that is the output's monitor")) +
                  "; the panel stays over the picture (--control-monitor window opens it in a window beside)";
  } else if (control) {
    screen.kind = ControlScreen::Kind::monitor;
    screen.monitor = wanted;
  }
  return screen;  // GLFW stays up for the windows that follow (one connection to the display, not two)
}

namespace {

}  // namespace

void WindowContext::on_monitor(GLFWmonitor* monitor, int event) {
  const char* name = glfwGetMonitorName(monitor);
  if (!name) return;
  for (WindowContext* w : g_windows) {
    if (!w || w->monitor_name_.empty() || w->monitor_name_ != name) continue;
    if (event == GLFW_DISCONNECTED && w->fullscreen_) {
      w->set_fullscreen(false);  // the show goes on in a window
      w->monitor_lost_ = true;
    } else if (event == GLFW_CONNECTED && w->monitor_lost_) {
      w->monitor_lost_ = false;
      w->monitor_ = w->monitor_name_;
      w->set_fullscreen(true);  // back where it was
    }
  }
}

// Dear ImGui's GLFW backend (1.86) takes the monitor callback for a no-op
// of its own and does not chain to the one before: the watch is set again
// after every ImGui start (its shutdown gives back the one it took).
void WindowContext::watch_monitors() { glfwSetMonitorCallback(&WindowContext::on_monitor); }

bool WindowContext::start_gui() {
  if (imgui_ready_) return true;
  if (ImGui::GetCurrentContext()) return false;  // another window holds it
  make_current();
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;
  ImGui_ImplGlfw_InitForOpenGL(window_, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  imgui_ready_ = true;
  watch_monitors();
  update_cursor();  // fullscreen: hidden unless wanted
  return true;
}

std::unique_ptr<WindowContext> WindowContext::open(const WindowOptions& options, std::string& error, bool& bad_input) {
  bad_input = false;
  if (!glfwInit()) {
    const char* description = nullptr;
    glfwGetError(&description);
    error = std::string("cannot open a window: ") + (description ? description : "GLFW failed to start") +
            " (is DISPLAY set? `render` works without one)";
    return nullptr;
  }
  std::unique_ptr<WindowContext> context(new WindowContext());
  GLFWmonitor* monitor = nullptr;
  int width = options.width, height = options.height;
  if (options.fullscreen || !options.monitor.empty()) {
    monitor = find_monitor(options.monitor, error);
    if (!monitor && !options.monitor.empty()) {
      bad_input = true;
      return nullptr;
    }
    if (const char* name = monitor ? glfwGetMonitorName(monitor) : nullptr) context->monitor_name_ = name;
    if (const GLFWvidmode* mode = monitor ? glfwGetVideoMode(monitor) : nullptr) {
      width = mode->width;
      height = mode->height;
    }
  }
  GLFWwindow* share = options.share_with ? options.share_with->window_ : nullptr;
  for (const auto& [major, minor] : {std::pair{4, 5}, std::pair{3, 3}}) {
    glfwDefaultWindowHints();
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, major);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, minor);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    context->window_ = glfwCreateWindow(width, height, options.title.c_str(), monitor, share);
    if (context->window_) break;
  }
  if (!context->window_) {
    const char* description = nullptr;
    glfwGetError(&description);
    error = std::string("cannot open a window: ") + (description ? description : "no OpenGL 3.3 core context");
    if (g_windows_open == 0) glfwTerminate();
    return nullptr;
  }
  ++g_windows_open;
  context->shares_ = options.share_with;
  if (!monitor && options.x >= 0 && options.y >= 0) glfwSetWindowPos(context->window_, options.x, options.y);
  context->fullscreen_ = monitor != nullptr;
  context->monitor_ = options.monitor;
  for (WindowContext*& slot : g_windows)
    if (!slot) {
      slot = context.get();
      break;
    }
  watch_monitors();
  context->windowed_width_ = options.width;
  context->windowed_height_ = options.height;
  glfwSetWindowUserPointer(context->window_, context.get());
  glfwSetKeyCallback(context->window_, &WindowContext::on_key);
  glfwMakeContextCurrent(context->window_);
  glfwSwapInterval(options.vsync ? 1 : 0);

  if (!options.gui) {
    context->update_cursor();
    return context;
  }
  context->start_gui();
  return context;
}

WindowContext::~WindowContext() {
  for (WindowContext*& slot : g_windows)
    if (slot == this) slot = nullptr;
  if (window_) glfwMakeContextCurrent(window_);  // its GUI's objects go with it
  gui_layer_.reset();
  if (imgui_ready_) {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
  }
  if (window_) glfwDestroyWindow(window_);
  if (window_) --g_windows_open;
  if (g_windows_open == 0) glfwTerminate();
  else if (shares_) shares_->make_current();  // the objects it shared are deleted with that one current
}

void WindowContext::make_current() { glfwMakeContextCurrent(window_); }

// A key is the GUI's while an item holds it. io.WantCaptureKeyboard and
// io.WantTextInput say so as of the last NewFrame: a text field clicked in
// the frame just drawn is active already (IsAnyItemActive) but not yet in
// them, and the first key typed into it would otherwise fire a hotkey.
void WindowContext::on_key(GLFWwindow* window, int key, int, int action, int mods) {
  if (action != GLFW_PRESS) return;
  auto* self = static_cast<WindowContext*>(glfwGetWindowUserPointer(window));
  if (ImGui::GetCurrentContext()) {
    const ImGuiIO& io = ImGui::GetIO();
    if (io.WantCaptureKeyboard || io.WantTextInput || ImGui::IsAnyItemActive()) return;
  }
  self->pending_keys_.push_back((mods & GLFW_MOD_SHIFT) ? key | shift_bit : key);
}

// glfwPollEvents delivers every window's events: a key for another window
// waits in its pending list until that window's poll.
void WindowContext::poll() {
  glfwPollEvents();
  keys_.swap(pending_keys_);
  pending_keys_.clear();
}

void WindowContext::frame_on_screen(int& x, int& y, int& width, int& height) const {
  glfwGetWindowPos(window_, &x, &y);
  glfwGetWindowSize(window_, &width, &height);
}

void WindowContext::feed_pointer(double x, double y, bool click) {
  glfwSetCursorPos(window_, x, y);
  if (GLFWcursorenterfun enter = glfwSetCursorEnterCallback(window_, nullptr)) {
    glfwSetCursorEnterCallback(window_, enter);
    enter(window_, GLFW_TRUE);
  }
  if (!click) return;
  if (GLFWmousebuttonfun button = glfwSetMouseButtonCallback(window_, nullptr)) {
    glfwSetMouseButtonCallback(window_, button);
    button(window_, GLFW_MOUSE_BUTTON_LEFT, GLFW_PRESS, 0);
    button(window_, GLFW_MOUSE_BUTTON_LEFT, GLFW_RELEASE, 0);
  }
}

void WindowContext::feed_mouse(float x, float y, bool down) {
  fed_mouse_ = true;
  fed_x_ = x;
  fed_y_ = y;
  fed_down_ = down;
}

void WindowContext::feed_key_press(int key, unsigned codepoint, bool shift) {
  GLFWkeyfun on_key = glfwSetKeyCallback(window_, nullptr);
  glfwSetKeyCallback(window_, on_key);
  GLFWcharfun on_char = glfwSetCharCallback(window_, nullptr);
  glfwSetCharCallback(window_, on_char);
  if (on_key) on_key(window_, key, 0, GLFW_PRESS, shift ? GLFW_MOD_SHIFT : 0);
  if (on_char && codepoint) on_char(window_, codepoint);
}

void WindowContext::feed_key_release(int key) {
  GLFWkeyfun on_key = glfwSetKeyCallback(window_, nullptr);
  glfwSetKeyCallback(window_, on_key);
  if (on_key) on_key(window_, key, 0, GLFW_RELEASE, 0);
}

bool WindowContext::should_close() const { return glfwWindowShouldClose(window_); }
void WindowContext::request_close() { glfwSetWindowShouldClose(window_, GLFW_TRUE); }
void WindowContext::framebuffer_size(int& width, int& height) const { glfwGetFramebufferSize(window_, &width, &height); }

void WindowContext::begin_gui() {
  if (!imgui_ready_) return;
  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  if (fed_mouse_) {  // a test's pointer instead of the window's
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(fed_x_, fed_y_);
    io.MouseDown[ImGuiMouseButton_Left] = fed_down_;
  }
  ImGui::NewFrame();
}

void WindowContext::end_frame(bool live_images) {
  if (!imgui_ready_) {
    glfwSwapBuffers(window_);
    return;
  }
  ImGui::Render();
  int width = 0, height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  if (live_images) {
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glViewport(0, 0, width, height);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  } else {
    if (!gui_layer_) gui_layer_ = std::make_unique<GuiLayer>();
    gui_layer_->draw(ImGui::GetDrawData(), 0, width, height);
  }
  glfwSwapBuffers(window_);
}

double WindowContext::refresh_rate() const {
  std::string error;
  GLFWmonitor* monitor = find_monitor(monitor_, error);
  if (!monitor) monitor = glfwGetPrimaryMonitor();
  const GLFWvidmode* mode = monitor ? glfwGetVideoMode(monitor) : nullptr;
  return mode && mode->refreshRate > 0 ? static_cast<double>(mode->refreshRate) : 0.0;
}

void WindowContext::set_fullscreen(bool fullscreen) {
  if (fullscreen == fullscreen_) return;
  if (fullscreen) {
    std::string error;
    GLFWmonitor* monitor = find_monitor(monitor_, error);
    const bool stand_in = !monitor;  // the one asked for is gone: the primary, without forgetting it
    if (!monitor) monitor = glfwGetPrimaryMonitor();
    const GLFWvidmode* mode = monitor ? glfwGetVideoMode(monitor) : nullptr;
    if (!mode) return;
    if (const char* name = glfwGetMonitorName(monitor); name && !stand_in) monitor_name_ = name;
    glfwGetWindowPos(window_, &windowed_x_, &windowed_y_);
    glfwGetWindowSize(window_, &windowed_width_, &windowed_height_);
    glfwSetWindowMonitor(window_, monitor, 0, 0, mode->width, mode->height, mode->refreshRate);
  } else {
    glfwSetWindowMonitor(window_, nullptr, windowed_x_, windowed_y_, windowed_width_, windowed_height_, GLFW_DONT_CARE);
  }
  fullscreen_ = fullscreen;
  update_cursor();
}

void WindowContext::want_cursor(bool wanted) {
  if (wanted == cursor_wanted_) return;
  cursor_wanted_ = wanted;
  update_cursor();
}

void WindowContext::update_cursor() {
  const bool hidden = fullscreen_ && !cursor_wanted_;
  // Dear ImGui's GLFW backend sets the cursor every frame (to NORMAL, with
  // its shape) unless told not to change it.
  if (imgui_ready_) {
    ImGuiIO& io = ImGui::GetIO();
    if (hidden) io.ConfigFlags |= ImGuiConfigFlags_NoMouseCursorChange;
    else io.ConfigFlags &= ~ImGuiConfigFlags_NoMouseCursorChange;
  }
  glfwSetInputMode(window_, GLFW_CURSOR, hidden ? GLFW_CURSOR_HIDDEN : GLFW_CURSOR_NORMAL);
}

bool WindowContext::cursor_hidden() const { return glfwGetInputMode(window_, GLFW_CURSOR) == GLFW_CURSOR_HIDDEN; }

}  // namespace cubism::render

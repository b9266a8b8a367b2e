// Several outputs. See view_outputs.hpp.
#include "app/view_outputs.hpp"

#include "live/log.hpp"
#include "render/fit.hpp"
#include "render/gl.hpp"

namespace cubism::app {

namespace {
constexpr int kWindowGap = 16;  // screen pixels between windows side by side
}  // namespace

struct ViewOutputs::Entry {
  render::OutputSpec spec;
  std::string name;  // "--output N (SPEC)"
  OutputMapping mapping;
  std::unique_ptr<render::RegionCopy> region;
  std::unique_ptr<render::RenderTarget> black;  // shown while its layer is not drawn
  std::unique_ptr<render::WindowContext> window;
  GLuint window_framebuffer = 0;  // the window's own (framebuffers are not shared): reads window_texture
  GLuint window_texture = 0;
  bool said_gl_error = false;
  std::unique_ptr<ShowOutputs> sinks;
};

ViewOutputs::ViewOutputs() = default;

// The windows' framebuffers go with their contexts current; then each
// window closes, the show's context current again for the rest.
ViewOutputs::~ViewOutputs() {
  for (const std::unique_ptr<Entry>& entry : entries_) {
    if (!entry->window) continue;
    entry->window->make_current();
    if (entry->window_framebuffer) glDeleteFramebuffers(1, &entry->window_framebuffer);
    entry->window.reset();
  }
  if (main_) main_->make_current();
}

Failure ViewOutputs::open(const std::vector<std::string>& specs, bool live_run) {
  watch_mappings_ = live_run;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    auto entry = std::make_unique<Entry>();
    if (std::string error = render::parse_output_spec(specs[i], entry->spec); !error.empty()) return Failure::bad_input(error);
    const render::OutputSpec& spec = entry->spec;
    entry->name = "--output " + spec.text;
    if (live_run && !spec.out.empty())
      return Failure::bad_input(entry->name + ": out= is render's (live records with record=FILE)");
    if (!live_run && (spec.window || !spec.record.empty() || !spec.v4l2.empty()))
      return Failure::bad_input(entry->name + ": render writes files only (out=FILE.mp4 or out=FOLDER/)");
    if (Failure failure = entry->mapping.open(spec.mapping, entry->name + " mapping")) return Failure::bad_input(entry->name + ": " + failure.message);
    wants_layers_ = wants_layers_ || spec.view.kind == render::OutputView::Kind::a ||
                    spec.view.kind == render::OutputView::Kind::b;
    wants_layer_b_ = wants_layer_b_ || spec.view.kind == render::OutputView::Kind::b;
    entries_.push_back(std::move(entry));
  }
  shown_.assign(entries_.size(), nullptr);
  return {};
}

Failure ViewOutputs::begin(GpuTools& tools, render::WindowContext* main, int width, int height, double fps,
                           render::OutputPolicy policy) {
  main_ = main;
  // Windowed outputs open in a row to the right of the show's window, none
  // over another (the show fullscreen: where the system puts them).
  int next_x = -1, next_y = -1;
  if (main && !main->fullscreen()) {
    int main_width = 0, main_height = 0;
    main->frame_on_screen(next_x, next_y, main_width, main_height);
    next_x += main_width + kWindowGap;
  }
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    Entry& entry = *entries_[i];
    const render::OutputSpec& spec = entry.spec;
    const render::PixelRect size = render::region_pixels(spec.view, width, height);
    try {
      if (spec.view.kind == render::OutputView::Kind::region)
        entry.region = std::make_unique<render::RegionCopy>(spec.view, width, height);
      entry.black = std::make_unique<render::RenderTarget>(width, height);
      entry.black->clear();
    } catch (const std::exception& e) {
      return Failure::failed(entry.name + ": " + e.what());
    }
    entry.mapping.attach(tools, size.width, size.height, watch_mappings_);  // render reads its files once
    if (spec.window) {
      if (!main) return Failure::bad_input(entry.name + ": a window needs live's own window (not headless)");
      render::WindowOptions options;
      options.width = size.width;
      options.height = size.height;
      options.fullscreen = !spec.monitor.empty();
      options.monitor = spec.monitor;
      options.vsync = false;  // the show's window paces the loop (view_outputs.hpp)
      options.gui = false;
      options.share_with = main;
      options.title = "Cubism: output " + std::to_string(i + 1) + " (" + spec.text + ")";
      if (!options.fullscreen && next_x >= 0) {
        options.x = next_x;
        options.y = next_y;
        next_x += size.width + kWindowGap;
      }
      std::string error;
      bool bad_input = false;
      entry.window = render::WindowContext::open(options, error, bad_input);
      main->make_current();
      if (!entry.window)
        return bad_input ? Failure::bad_input(entry.name + ": " + error) : Failure::failed(entry.name + ": " + error);
    }
    if (spec.has_sink()) {
      entry.sinks = std::make_unique<ShowOutputs>(policy);
      if (Failure failure = entry.sinks->write_file(spec.out)) return Failure::bad_input(entry.name + ": " + failure.message);
      if (!spec.record.empty()) entry.sinks->record(spec.record);
      if (!spec.v4l2.empty()) entry.sinks->loop_back(spec.v4l2);
      if (Failure failure = entry.sinks->begin(size.width, size.height, fps)) {
        failure.message = entry.name + ": " + failure.message;
        return failure;
      }
    }
    live::log_info(entry.name + ": " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                   (entry.mapping.mapped() ? ", mapped" : "") +
                   (entry.window ? (spec.monitor.empty() ? ", in a window" : ", fullscreen on monitor " + spec.monitor) : ""));
  }
  return {};
}

const render::RenderTarget* ViewOutputs::layer_a_of(const Mixer& mixer, render::RenderTarget& picture) {
  if (const render::RenderTarget* a = mixer.layer_picture(0)) return a;
  return mixer.layer_picture(1) ? nullptr : &picture;  // nothing over layer a: the picture is a alone
}

Failure ViewOutputs::present(render::RenderTarget& picture, const render::RenderTarget* layer_a,
                             const render::RenderTarget* layer_b) {
  Failure first;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    Entry& entry = *entries_[i];
    const render::RenderTarget* source = &picture;
    if (entry.spec.view.kind == render::OutputView::Kind::a) source = layer_a;
    if (entry.spec.view.kind == render::OutputView::Kind::b) source = layer_b;
    if (!source) source = entry.black.get();
    // The outputs only read it (OutputSet, the mapping pass, the blit): the layers' pictures are the mixer's.
    render::RenderTarget* view = const_cast<render::RenderTarget*>(source);
    if (entry.region) view = &entry.region->copy(*view);
    render::RenderTarget& shown = entry.mapping.apply(*view);
    shown_[i] = &shown;
    if (entry.sinks)
      if (Failure failed = entry.sinks->present(shown); failed && !first) {
        failed.message = entry.name + ": " + failed.message;
        first = std::move(failed);
      }
    if (entry.window) show_in_window(entry, shown);
  }
  return first;
}

void ViewOutputs::show_in_window(Entry& entry, render::RenderTarget& picture) {
  if (entry.window->should_close()) {
    live::log_warning(entry.name + ": its window was closed (the show goes on)");
    entry.window->make_current();
    if (entry.window_framebuffer) glDeleteFramebuffers(1, &entry.window_framebuffer);
    entry.window_framebuffer = 0;
    entry.window.reset();  // the show's context current again
    main_->make_current();
    return;
  }
  glFlush();  // what the show's context drew is there for the window's context to read
  entry.window->make_current();
  if (entry.window_texture != picture.colour_texture()) {  // once (the picture an output gets stays the same)
    if (!entry.window_framebuffer) glGenFramebuffers(1, &entry.window_framebuffer);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, entry.window_framebuffer);
    glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, picture.colour_texture(), 0);
    entry.window_texture = picture.colour_texture();
  }
  int width = 0, height = 0;
  entry.window->framebuffer_size(width, height);
  const auto [x, y, w, h] = render::letterbox(width, height, picture.width(), picture.height());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glViewport(0, 0, width, height);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, entry.window_framebuffer);
  glBlitFramebuffer(0, 0, picture.width(), picture.height(), x, y, x + w, y + h, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  if (std::string error = render::take_gl_error(); !error.empty() && !std::exchange(entry.said_gl_error, true))
    live::log_error(entry.name + ": its window cannot show the picture (" + error + "; the show goes on)");
  entry.window->end_frame();  // swap interval 0: no wait
  main_->make_current();
}

void ViewOutputs::check_in() {
  for (const std::unique_ptr<Entry>& entry : entries_) {
    entry->mapping.reload_if_changed();
    if (entry->window) entry->window->poll();  // its keys are not the performer's: dropped
  }
}

Failure ViewOutputs::finish() {
  Failure first;
  for (const std::unique_ptr<Entry>& entry : entries_)
    if (entry->sinks)
      if (Failure failed = entry->sinks->finish(); failed && !first) {
        failed.message = entry->name + ": " + failed.message;
        first = std::move(failed);
      }
  return first;
}

void ViewOutputs::abort() {
  for (const std::unique_ptr<Entry>& entry : entries_)
    if (entry->sinks) entry->sinks->abort();
}

}  // namespace cubism::app

// Several outputs (`--output SPEC`, app/view_outputs.hpp) from one frame
// loop: each output its own view (a region for one projector of a pair,
// layer a or b alone) and its own mapping, read back and checked against the
// full picture at the mapped points; layer a alone equal to a run with only
// layer a; the camera frames uploaded once whatever the outputs; a bad spec
// refused in one line. The input is synth:pan, textured everywhere (a
// pixel out of place shows). Live runs under Xvfb (the suite starts it) with the
// outputs' windows beside the show's, and a recording takes layer a while
// the window shows the mix.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "capture/frame.hpp"
#include "render/frame_ring.hpp"
#include "render/output_view.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

namespace fs = std::filesystem;

bool have_display() { return std::getenv("DISPLAY") != nullptr; }
#define NEEDS_DISPLAY() \
  ASSERT_TRUE(have_display()) << "no X display: run the suite through `make test`, which starts Xvfb"

fs::path fresh_folder(const std::string& name) {
  const fs::path path = fs::temp_directory_path() / ("cubism-several-outputs-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(path);
  fs::create_directories(path);
  return path;
}

// The middle half of the output shows the whole picture: output (x, y) in it
// shows the picture at (2 (x - W/4), 2 (y - H/4)).
std::string write_middle_pin(const fs::path& folder) {
  const fs::path path = folder / "middle.toml";
  std::ofstream(path) << "[corner_pin]\ncorners = [[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.75]]\n";
  return path.string();
}

const std::uint8_t* pixel(const capture::PixelBuffer& image, int x, int y) {
  return image.rgb.data() + (static_cast<std::size_t>(y) * image.width + x) * 3;
}

// Whether `image` at (x, y) is, channel by channel, within the values the
// picture has within a pixel of (px, py): what a linear sample there gives.
bool within_a_pixel(const capture::PixelBuffer& image, int x, int y, const capture::PixelBuffer& picture, double px,
                    double py) {
  const int x0 = std::clamp(static_cast<int>(px) - 1, 0, picture.width - 1), x1 = std::clamp(static_cast<int>(px) + 1, 0, picture.width - 1);
  const int y0 = std::clamp(static_cast<int>(py) - 1, 0, picture.height - 1), y1 = std::clamp(static_cast<int>(py) + 1, 0, picture.height - 1);
  for (int c = 0; c < 3; ++c) {
    int low = 255, high = 0;
    for (int yy = y0; yy <= y1; ++yy)
      for (int xx = x0; xx <= x1; ++xx) {
        low = std::min<int>(low, pixel(picture, xx, yy)[c]);
        high = std::max<int>(high, pixel(picture, xx, yy)[c]);
      }
    const int value = pixel(image, x, y)[c];
    if (value < low - 3 || value > high + 3) return false;
  }
  return true;
}

// A region view is the picture's pixels, exactly.
void expect_region_of(const capture::PixelBuffer& view, const capture::PixelBuffer& full, int left, int top) {
  int wrong = 0;
  for (int y = 0; y < view.height; ++y)
    for (int x = 0; x < view.width; ++x)
      if (!std::equal(pixel(view, x, y), pixel(view, x, y) + 3, pixel(full, left + x, top + y))) ++wrong;
  EXPECT_EQ(wrong, 0) << "pixels of the region that are not the picture's";
}

// The middle pin: inside the middle half, the picture within a pixel; black at the corners.
void expect_middle_pin_of(const capture::PixelBuffer& view, const capture::PixelBuffer& full) {
  ASSERT_EQ(view.width, full.width);
  ASSERT_EQ(view.height, full.height);
  int wrong = 0, checked = 0;
  for (int y = view.height / 4 + 2; y < view.height * 3 / 4 - 2; y += 3)
    for (int x = view.width / 4 + 2; x < view.width * 3 / 4 - 2; x += 3) {
      const double px = 2.0 * (x + 0.5 - view.width / 4.0) - 0.5, py = 2.0 * (y + 0.5 - view.height / 4.0) - 0.5;
      ++checked;
      if (!within_a_pixel(view, x, y, full, px, py)) ++wrong;
    }
  EXPECT_GT(checked, 100);
  EXPECT_EQ(wrong, 0) << "of " << checked << " points of the mapped view, not the picture's within a pixel";
  for (auto [x, y] : {std::pair{2, 2}, {view.width - 3, view.height - 3}})
    EXPECT_LT(pixel(view, x, y)[0] + pixel(view, x, y)[1] + pixel(view, x, y)[2], 6) << "outside the pin: black";
}

// X11 (at the end of the file: its macros clash with the rest): the
// picture in this process's window of `title`, as the X server holds it,
// RGB8 top row first (empty: no such window); and that window closed as a
// window manager closes it.
capture::PixelBuffer grab_own_window(const std::string& title);
bool close_own_window(const std::string& title);

app::SessionOptions index_options() {
  app::SessionOptions o;
  o.input = "synth:pan?size=320x240";
  o.frames = 3;
  o.presets_folder = "/nonexistent";
  return o;
}

// ---- the spec ----

TEST(OutputSpec, ViewsAndSinks) {
  render::OutputSpec spec;
  ASSERT_EQ(render::parse_output_spec("view=left,overlap=0.2,monitor=1,mapping=l.toml", spec), "");
  EXPECT_EQ(spec.view.kind, render::OutputView::Kind::region);
  EXPECT_DOUBLE_EQ(spec.view.x, 0.0);
  EXPECT_DOUBLE_EQ(spec.view.width, 0.6);
  EXPECT_TRUE(spec.window);
  EXPECT_EQ(spec.monitor, "1");
  EXPECT_EQ(spec.mapping, "l.toml");
  ASSERT_EQ(render::parse_output_spec("view=right,overlap=0.2", spec), "");
  EXPECT_DOUBLE_EQ(spec.view.x, 0.4);
  EXPECT_TRUE(spec.window) << "no sink named: a window";
  ASSERT_EQ(render::parse_output_spec("view=b,v4l2=/dev/video10", spec), "");
  EXPECT_EQ(spec.view.kind, render::OutputView::Kind::b);
  EXPECT_FALSE(spec.window);
  EXPECT_EQ(spec.v4l2, "/dev/video10");
  ASSERT_EQ(render::parse_output_spec("view=region:0.25:0:0.5:1,record=a.mkv", spec), "");
  const render::PixelRect rect = render::region_pixels(spec.view, 320, 240);
  EXPECT_EQ(rect.x, 80);
  EXPECT_EQ(rect.width, 160);
  EXPECT_EQ(rect.height, 240);
  for (const char* bad : {"", "view=middle", "view=region:0.5:0:0.75:1", "view=full,overlap=0.1", "view=left,overlap=0.7",
                          "colour=red", "view", "mapping="}) {
    const std::string error = render::parse_output_spec(bad, spec);
    EXPECT_NE(error, "") << bad;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
}

TEST(OutputSpec, ABadSpecIsRefusedInOneLine) {
  app::SessionOptions o = index_options();
  o.outputs = {"view=full,out=" + fresh_folder("bad").string() + "/", "view=sideways"};
  app::SessionResult run = app::run_render(o);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(run.error, "--output view=sideways: view sideways: must be full, a, b, left, right or region:X:Y:W:H");
  o.outputs = {"view=left,window"};  // render writes files only
  run = app::run_render(o);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.error.find("render writes files only"), std::string::npos) << run.error;
  const test::CommandResult cli = test::run_cubism("render --input synth:index --frames 1 --out " +
                                                    fresh_folder("cli").string() + "/ --output view=sideways");
  EXPECT_EQ(cli.status, 2);
  EXPECT_NE(cli.output.find("--output view=sideways: view sideways"), std::string::npos) << cli.output;
}

// ---- render: two outputs of one loop ----

TEST(RenderOutputs, RegionsAndAMappedViewFromOneLoopUploadingEachFrameOnce) {
  const fs::path folder = fresh_folder("render");
  app::SessionOptions o = index_options();
  const std::int64_t before_one = render::FrameRing::uploads_in_process();
  app::SessionResult run = app::run_render(o);
  ASSERT_EQ(run.exit_code, 0) << run.error;
  const std::int64_t uploads_alone = render::FrameRing::uploads_in_process() - before_one;

  o.outputs = {"view=left,overlap=0.2,out=" + (folder / "left").string() + "/",
               "view=full,mapping=" + write_middle_pin(folder) + ",out=" + (folder / "middle").string() + "/",
               "view=region:0.25:0.5:0.5:0.25,out=" + (folder / "quarter").string() + "/"};
  capture::PixelBuffer full, left, middle, quarter;
  const std::int64_t before_two = render::FrameRing::uploads_in_process();
  run = app::run_render(o, [&](app::FrameReport& r) {
    ASSERT_NE(r.outputs, nullptr);
    ASSERT_EQ(r.outputs->size(), 3u);
    if (r.k != 2) return;
    full = r.target->read_back();
    left = (*r.outputs)[0]->read_back();
    middle = (*r.outputs)[1]->read_back();
    quarter = (*r.outputs)[2]->read_back();
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_EQ(render::FrameRing::uploads_in_process() - before_two, uploads_alone)
      << "three more outputs upload the same frames as none";
  EXPECT_GT(uploads_alone, 0);
  ASSERT_EQ(left.width, 192);  // 0.6 of 320
  ASSERT_EQ(left.height, 240);
  expect_region_of(left, full, 0, 0);
  expect_middle_pin_of(middle, full);
  ASSERT_EQ(quarter.width, 160);
  ASSERT_EQ(quarter.height, 60);
  expect_region_of(quarter, full, 80, 120);  // y down: rows 120..179 of the picture
  // What the outputs' files hold is what they got.
  const capture::PixelBuffer left_file = test::read_png(folder / "left" / "frame_00002.png");
  EXPECT_EQ(left_file.rgb, left.rgb);
  const capture::PixelBuffer middle_file = test::read_png(folder / "middle" / "frame_00002.png");
  EXPECT_EQ(middle_file.rgb, middle.rgb);
}

TEST(RenderOutputs, LayerAAloneEqualsARunWithOnlyLayerA) {
  const fs::path folder = fresh_folder("layers");
  app::SessionOptions only_a = index_options();
  capture::PixelBuffer alone;
  app::SessionResult run = app::run_render(only_a, [&](app::FrameReport& r) {
    if (r.k == 2) alone = r.target->read_back();
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;

  app::SessionOptions mixed = index_options();
  mixed.style_b = "voronoi";
  mixed.sets = {"mix.crossfade=0.5"};
  mixed.outputs = {"view=a,out=" + (folder / "a").string() + "/", "view=b,out=" + (folder / "b").string() + "/"};
  capture::PixelBuffer mix, a, b;
  run = app::run_render(mixed, [&](app::FrameReport& r) {
    if (r.k != 2) return;
    mix = r.target->read_back();
    a = (*r.outputs)[0]->read_back();
    b = (*r.outputs)[1]->read_back();
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_EQ(a.rgb, alone.rgb) << "layer a alone is not the run with only layer a";
  EXPECT_NE(mix.rgb, a.rgb) << "the mix shows layer b too";
  EXPECT_NE(b.rgb, a.rgb);
  EXPECT_NE(b.rgb, mix.rgb);
}

// A view of layer b shows b while the crossfader is at a (a cue monitor):
// the same picture as at crossfade 0.5, while the mix shows a alone.
TEST(RenderOutputs, LayerBAloneIsDrawnWhileTheCrossfaderIsAtA) {
  const fs::path folder = fresh_folder("layer_b");
  capture::PixelBuffer b_at_half, b_at_a, mix_at_a, alone;
  for (const char* crossfade : {"0.5", "0"}) {
    app::SessionOptions o = index_options();
    o.style_b = "voronoi";
    o.sets = {std::string("mix.crossfade=") + crossfade};
    o.outputs = {"view=b,out=" + (folder / crossfade).string() + "/"};
    app::SessionResult run = app::run_render(o, [&](app::FrameReport& r) {
      if (r.k != 2) return;
      (crossfade[0] == '0' && crossfade[1] == 0 ? b_at_a : b_at_half) = (*r.outputs)[0]->read_back();
      if (crossfade[1] == 0) mix_at_a = r.target->read_back();
    });
    ASSERT_EQ(run.exit_code, 0) << run.error;
  }
  app::SessionResult run = app::run_render(index_options(), [&](app::FrameReport& r) {
    if (r.k == 2) alone = r.target->read_back();
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  ASSERT_FALSE(b_at_a.rgb.empty());
  EXPECT_EQ(b_at_a.rgb, b_at_half.rgb) << "layer b alone depends on the crossfader";
  EXPECT_EQ(mix_at_a.rgb, alone.rgb) << "at a, the mix shows layer a alone";
  EXPECT_NE(b_at_a.rgb, alone.rgb);
}

// ---- live: two windows from one loop, and a recording of layer a ----

TEST(LiveOutputs, TwoWindowsEachItsViewAndMappingFromOneLoop) {
  NEEDS_DISPLAY();
  const fs::path folder = fresh_folder("live");
  app::SessionOptions o = index_options();
  o.input = "synth:pan?size=320x240&fps=30";
  o.frames = 12;
  o.fps = 30;
  o.panel = false;
  o.outputs = {"view=right,overlap=0.1,window", "view=full,window,mapping=" + write_middle_pin(folder)};
  capture::PixelBuffer full, right, middle, right_on_screen;
  int reports = 0;
  const std::int64_t before = render::FrameRing::uploads_in_process();
  app::SessionResult run = app::run_live(o, [&](app::FrameReport& r) {
    ASSERT_NE(r.outputs, nullptr);
    ASSERT_EQ(r.outputs->size(), 2u);
    ++reports;
    if (r.k != 8) return;
    full = r.target->read_back();
    right = (*r.outputs)[0]->read_back();
    middle = (*r.outputs)[1]->read_back();
    right_on_screen = grab_own_window("Cubism: output 1 (" + o.outputs[0] + ")");  // swapped before this report
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_EQ(reports, 12);
  const std::int64_t uploads = render::FrameRing::uploads_in_process() - before;
  EXPECT_GT(uploads, 0);
  EXPECT_LE(uploads, run.stats.frames_in) << "a camera frame uploaded more than once";
  ASSERT_EQ(right.width, 176);  // 0.55 of 320, from 144
  expect_region_of(right, full, 144, 0);
  expect_middle_pin_of(middle, full);
  // Its window shows it (the window is the view's size: pixel for pixel).
  ASSERT_EQ(right_on_screen.width, right.width);
  ASSERT_EQ(right_on_screen.height, right.height);
  EXPECT_EQ(right_on_screen.rgb, right.rgb);
}

TEST(LiveOutputs, AnOutputsWindowClosedTheShowGoesOn) {
  NEEDS_DISPLAY();
  app::SessionOptions o = index_options();
  o.input = "synth:pan?size=320x240&fps=30";
  o.frames = 10;
  o.fps = 30;
  o.panel = false;
  o.outputs = {"view=left,window", "view=right,window"};
  int reports = 0;
  capture::PixelBuffer right, right_on_screen;
  app::SessionResult run = app::run_live(o, [&](app::FrameReport& r) {
    ++reports;
    if (r.k == 2) {
      EXPECT_TRUE(close_own_window("Cubism: output 1 (view=left,window)"));
    }
    if (r.k == 8) {
      right = (*r.outputs)[1]->read_back();
      right_on_screen = grab_own_window("Cubism: output 2 (view=right,window)");
    }
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_EQ(reports, 10) << "the show stopped with an output's window";
  EXPECT_EQ(right_on_screen.rgb, right.rgb) << "the other output's window shows on";
}

TEST(LiveOutputs, ARecordingTakesLayerAWhileTheWindowShowsTheMix) {
  NEEDS_DISPLAY();
  const fs::path folder = fresh_folder("record");
  const fs::path file = folder / "a.mkv";
  app::SessionOptions o = index_options();
  o.input = "synth:pan?size=320x240&fps=30";
  o.frames = 10;
  o.fps = 30;
  o.panel = false;
  o.style_b = "voronoi";
  o.sets = {"mix.crossfade=0.5"};
  o.outputs = {"view=a,record=" + file.string()};
  std::vector<capture::PixelBuffer> a, mix;
  app::SessionResult run = app::run_live(o, [&](app::FrameReport& r) {
    a.push_back((*r.outputs)[0]->read_back());
    mix.push_back(r.target->read_back());
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  ASSERT_EQ(a.size(), 10u);
  std::unique_ptr<capture::FrameSource> recording = test::open_source(file.string(), false);
  ASSERT_NE(recording, nullptr);
  int read = 0, nearer_a = 0;
  for (capture::NextResult next = recording->next(std::chrono::seconds(5));
       read < 10 && next.status == capture::NextStatus::frame; next = recording->next(std::chrono::seconds(5))) {
    const double to_a = test::psnr(*next.frame.pixels, a[static_cast<std::size_t>(read)]);
    const double to_mix = test::psnr(*next.frame.pixels, mix[static_cast<std::size_t>(read)]);
    if (to_a > 30.0 && to_a > to_mix + 3.0) ++nearer_a;
    ++read;
  }
  EXPECT_GE(read, 8) << "frames recorded";
  EXPECT_EQ(nearer_a, read) << "recorded frames that are layer a's (not the mix the window shows)";
}

}  // namespace
}  // namespace cubism

// Xlib last: its macros (None, Bool, Status ...) would clash above.
#include <X11/Xatom.h>
#include <X11/Xlib.h>
#include <X11/Xutil.h>

namespace cubism {
namespace {

// This process's top-level window of `title` (another test's, on the same server, is not).
Window find_own_window(Display* display, const std::string& title) {
  const Atom pid_atom = XInternAtom(display, "_NET_WM_PID", False);
  Window root = DefaultRootWindow(display), parent = 0, found = 0;
  Window* children = nullptr;
  unsigned count = 0;
  if (!XQueryTree(display, root, &root, &parent, &children, &count)) return 0;
  for (unsigned i = 0; i < count && !found; ++i) {
    char* name = nullptr;
    if (!XFetchName(display, children[i], &name) || !name) continue;
    const bool titled = title == name;
    XFree(name);
    if (!titled) continue;
    Atom type = 0;
    int format = 0;
    unsigned long items = 0, after = 0;
    unsigned char* data = nullptr;
    const bool ours = XGetWindowProperty(display, children[i], pid_atom, 0, 1, False, XA_CARDINAL, &type, &format, &items,
                                         &after, &data) == Success &&
                      data && items == 1 && static_cast<pid_t>(*reinterpret_cast<unsigned long*>(data)) == getpid();
    if (data) XFree(data);
    if (ours) found = children[i];
  }
  if (children) XFree(children);
  return found;
}

capture::PixelBuffer grab_own_window(const std::string& title) {
  capture::PixelBuffer picture;
  Display* display = XOpenDisplay(nullptr);
  if (!display) return picture;
  if (const Window window = find_own_window(display, title)) {
    XWindowAttributes attributes{};
    XGetWindowAttributes(display, window, &attributes);
    if (XImage* image = XGetImage(display, window, 0, 0, static_cast<unsigned>(attributes.width),
                                  static_cast<unsigned>(attributes.height), AllPlanes, ZPixmap)) {
      picture.resize(attributes.width, attributes.height);
      for (int y = 0; y < attributes.height; ++y)
        for (int x = 0; x < attributes.width; ++x) {
          const unsigned long value = XGetPixel(image, x, y);
          std::uint8_t* out = picture.rgb.data() + (static_cast<std::size_t>(y) * attributes.width + x) * 3;
          out[0] = static_cast<std::uint8_t>((value & image->red_mask) >> __builtin_ctzl(image->red_mask));
          out[1] = static_cast<std::uint8_t>((value & image->green_mask) >> __builtin_ctzl(image->green_mask));
          out[2] = static_cast<std::uint8_t>((value & image->blue_mask) >> __builtin_ctzl(image->blue_mask));
        }
      XDestroyImage(image);
    }
  }
  XCloseDisplay(display);
  return picture;
}

bool close_own_window(const std::string& title) {
  Display* display = XOpenDisplay(nullptr);
  if (!display) return false;
  bool sent = false;
  if (const Window window = find_own_window(display, title)) {
    XEvent event{};
    event.xclient.type = ClientMessage;
    event.xclient.window = window;
    event.xclient.message_type = XInternAtom(display, "WM_PROTOCOLS", False);
    event.xclient.format = 32;
    event.xclient.data.l[0] = static_cast<long>(XInternAtom(display, "WM_DELETE_WINDOW", False));
    event.xclient.data.l[1] = CurrentTime;
    sent = XSendEvent(display, window, False, NoEventMask, &event) != 0;
  }
  XSync(display, False);
  XCloseDisplay(display);
  return sent;
}

}  // namespace
}  // namespace cubism

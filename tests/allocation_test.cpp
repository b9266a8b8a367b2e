// No heap allocation in a steady frame on the main (GL) thread: this binary
// replaces the global operator new and delete (every variant) and counts the
// calls the main thread makes between the frame callbacks of two frames,
// after a warm-up, for every style, live (headless, paced, with a presets
// folder of several styles, a bindings file and a watched shader folder) and
// render. Frames the live loop drops or waits through count too: the window
// is from one presented frame to the next, whatever the clock did.
// On failure the first allocations after the warm-up are printed with their
// call stacks (recorded into a preallocated buffer, so recording allocates
// nothing itself).
#include <gtest/gtest.h>

#include <cxxabi.h>
#include <execinfo.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include "app/controls.hpp"
#include "app/installation.hpp"
#include "app/session.hpp"
#include "render/shader_library.hpp"
#include "test_support.hpp"

namespace {

// Only the main thread ever sets `counting`, so only it touches the rest.
thread_local bool counting = false;
std::uint64_t news = 0, deletes = 0;

// Call stacks of distinct call sites (the same site again only counts).
constexpr int kTraces = 24, kDepth = 48, kSiteDepth = 8;
struct Trace {
  bool is_new = false;
  std::size_t bytes = 0;
  std::int64_t frame = -1;  // the first measured frame it happened in
  std::uint64_t times = 0;
  int depth = 0;
  void* frames[kDepth];
};
std::array<Trace, kTraces> traces;
int trace_count = 0;
bool traces_full = false;  // a call site went unrecorded
std::int64_t current_frame = -1;

[[maybe_unused]] const int unwinder_loaded = [] {
  void* frames[4];
  return backtrace(frames, 4);
}();

void note(bool is_new, std::size_t bytes) {
  if (!counting) return;
  if (is_new) ++news;
  else ++deletes;
  void* frames[kDepth];
  const int depth = backtrace(frames, kDepth);  // the unwinder is loaded: allocates nothing now
  for (int i = 0; i < trace_count; ++i) {
    Trace& known = traces[static_cast<std::size_t>(i)];
    if (known.is_new == is_new && known.depth == depth &&
        std::memcmp(known.frames, frames, sizeof(void*) * static_cast<std::size_t>(std::min(depth, kSiteDepth))) == 0) {
      ++known.times;
      return;
    }
  }
  if (trace_count == kTraces) {
    traces_full = true;
    return;
  }
  Trace& trace = traces[static_cast<std::size_t>(trace_count++)];
  trace.is_new = is_new;
  trace.bytes = bytes;
  trace.frame = current_frame;
  trace.times = 1;
  trace.depth = depth;
  std::memcpy(trace.frames, frames, sizeof(void*) * static_cast<std::size_t>(depth));
}

void* allocate(std::size_t bytes) {
  note(true, bytes);
  if (void* p = std::malloc(bytes ? bytes : 1)) return p;
  throw std::bad_alloc();
}
void* allocate_nothrow(std::size_t bytes) noexcept {
  note(true, bytes);
  return std::malloc(bytes ? bytes : 1);
}
void* allocate_aligned(std::size_t bytes, std::align_val_t align) {
  note(true, bytes);
  void* p = nullptr;
  const std::size_t alignment = std::max(static_cast<std::size_t>(align), sizeof(void*));
  if (posix_memalign(&p, alignment, bytes ? bytes : 1) != 0) throw std::bad_alloc();
  return p;
}
void* allocate_aligned_nothrow(std::size_t bytes, std::align_val_t align) noexcept {
  note(true, bytes);
  void* p = nullptr;
  const std::size_t alignment = std::max(static_cast<std::size_t>(align), sizeof(void*));
  return posix_memalign(&p, alignment, bytes ? bytes : 1) == 0 ? p : nullptr;
}
void release(void* p) noexcept {
  if (!p) return;
  note(false, 0);
  std::free(p);
}

}  // namespace

void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return allocate_nothrow(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return allocate_nothrow(n); }
void* operator new(std::size_t n, std::align_val_t a) { return allocate_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return allocate_aligned(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate_aligned_nothrow(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate_aligned_nothrow(n, a);
}
void operator delete(void* p) noexcept { release(p); }
void operator delete[](void* p) noexcept { release(p); }
void operator delete(void* p, std::size_t) noexcept { release(p); }
void operator delete[](void* p, std::size_t) noexcept { release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete(void* p, std::align_val_t) noexcept { release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { release(p); }

namespace cubism {
namespace {

constexpr std::int64_t kWarmUp = 40;    // frames: buffers grow, the look-ahead fills, files are first read
constexpr std::int64_t kMeasured = 40;  // frames counted after it (a live run polls its files about 6 times)
const char* const kStyles[] = {"mosaic", "impressionist", "mondrian", "shards", "voronoi", "timeslice"};

// What the main thread allocated and freed in the measured frames.
struct Count {
  std::uint64_t news = 0, deletes = 0;
  std::int64_t frames = 0;  // measured frames presented
  std::vector<std::string> sites;  // the call stack of each distinct call site (the first kTraces)
  bool every_site_recorded = true;
  std::string where;               // all of them, to print
  // Whether every allocation and free came through `function` (a known cause, not yet fixed).
  bool all_through(const char* function) const {
    return every_site_recorded && std::all_of(sites.begin(), sites.end(), [&](const std::string& site) {
             return site.find(function) != std::string::npos;
           });
  }
};

std::vector<std::string> describe_traces() {
  std::vector<std::string> sites;
  for (int i = 0; i < trace_count; ++i) {
    const Trace& trace = traces[static_cast<std::size_t>(i)];
    std::string out = std::string(trace.is_new ? "new (" + std::to_string(trace.bytes) + " bytes)" : "delete") + " x" +
           std::to_string(trace.times) + ", first in measured frame " + std::to_string(trace.frame) + ":\n";
    char** symbols = backtrace_symbols(trace.frames, trace.depth);
    for (int f = 2; f < trace.depth && symbols; ++f) {  // 0, 1: the hook itself
      std::string line = symbols[f];
      // "binary(mangled+0x12) [0x...]": the name demangled.
      const std::size_t open = line.find('('), plus = line.find('+', open == std::string::npos ? 0 : open);
      if (open != std::string::npos && plus != std::string::npos && plus > open + 1) {
        int status = -1;
        char* name = abi::__cxa_demangle(line.substr(open + 1, plus - open - 1).c_str(), nullptr, nullptr, &status);
        if (status == 0 && name) line = "    " + std::string(name);
        else line = "    " + line;
        std::free(name);
      } else {
        line = "    " + line;
      }
      out += line + "\n";
      if (line.find("testing::") != std::string::npos) break;  // the rest is GoogleTest
    }
    std::free(symbols);
    sites.push_back(std::move(out));
  }
  return sites;
}

// Counts from the callback of frame `start` to that of frame start + kMeasured.
class FrameCounter {
 public:
  void start_at(std::int64_t k) { start_ = k; }
  void on_frame(app::FrameReport& report) {
    if (report.k == start_) {
      news = deletes = 0;
      trace_count = 0;
      traces_full = false;
      current_frame = 0;
      counting = true;
      return;
    }
    if (!counting) return;
    ++current_frame;
    ++frames_;
    if (report.k >= start_ + kMeasured) {
      counting = false;
      report.quit = true;
    }
  }
  Count finish() {
    counting = false;
    Count count;
    count.news = news;
    count.deletes = deletes;
    count.frames = frames_;
    if (news || deletes) {
      count.sites = describe_traces();
      count.every_site_recorded = !traces_full;
      for (const std::string& site : count.sites) count.where += site;
    }
    return count;
  }

 private:
  std::int64_t start_ = kWarmUp;
  std::int64_t frames_ = 0;
};

void write(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

// A presets folder with presets of every style (and one broken file), a
// bindings file and a folder of every shader, as a performer's set-up has.
class SteadyFrame : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(presets());
    for (const char* style : kStyles) {
      write(presets() / (std::string(style) + "-a.toml"),
            "style = \"" + std::string(style) + "\"\nfade = 1.0\n[params]\n\"post.saturation\" = 0.9\n");
      write(presets() / (std::string(style) + "-b.toml"),
            "style = \"" + std::string(style) + "\"\n[params]\n\"post.contrast\" = 1.2\n\"mix.master\" = 1.0\n");
    }
    write(presets() / "calm.toml",
          "style = \"mosaic\"\nfade = 2.0\n[params]\n\"mosaic.grid_x\" = 10\n\"mosaic.grid_y\" = 8\n");
    write(presets() / "broken.toml", "style = \"mosaic\"\n[params\n");
    write(folder.path() / "bindings.toml",
          "[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"post.saturation\"\n\n"
          "[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"preset\"\ntarget = \"calm\"\n");
    std::filesystem::create_directories(shaders());
    for (const auto& file : std::filesystem::directory_iterator(std::filesystem::path(CUBISM_TEST_DATA) / ".." / "shaders"))
      std::filesystem::copy_file(file.path(), shaders() / file.path().filename());
  }
  std::filesystem::path presets() const { return folder.path() / "presets"; }
  std::filesystem::path shaders() const { return folder.path() / "shaders"; }

  app::SessionOptions live_options(const char* style) const {
    app::SessionOptions o;
    o.input = "synth:ball";
    o.style = style;
    o.window = false;
    o.osc_port = -1;
    o.presets_folder = presets().string();
    o.bindings_file = (folder.path() / "bindings.toml").string();
    o.shader_dir = shaders().string();
    o.frames = kWarmUp + kMeasured + 10;
    return o;
  }

  test::TempFolder folder{"allocation"};
};

void expect_none(const Count& count, const app::SessionResult& result) {
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(count.frames, kMeasured) << "the run ended before the measured frames";
  EXPECT_TRUE(count.news == 0 && count.deletes == 0)
      << count.news << " allocations and " << count.deletes << " frees on the main thread in " << kMeasured
      << " steady frames; call sites (first " << kTraces << "):\n"
      << count.where;
}

TEST_P(SteadyFrame, LiveAllocatesNothingOnTheMainThread) {
  FrameCounter counter;
  const app::SessionResult result =
      app::run_live(live_options(GetParam()), [&](app::FrameReport& r) { counter.on_frame(r); });
  expect_none(counter.finish(), result);
}

TEST_P(SteadyFrame, RenderAllocatesNothingOnTheMainThread) {
  app::SessionOptions o;
  o.input = "synth:ball?frames=120";
  o.style = GetParam();
  o.presets_folder = presets().string();
  o.bindings_file = (folder.path() / "bindings.toml").string();
  o.shader_dir = shaders().string();
  FrameCounter counter;
  const app::SessionResult result = app::run_render(o, [&](app::FrameReport& r) { counter.on_frame(r); });
  expect_none(counter.finish(), result);
}

// The counter itself: it sees the main thread's allocations in the window, and no other thread's.
TEST(AllocationCounter, SeesTheMainThreadsAllocationsAndNoOtherThreads) {
  FrameCounter counter;
  app::FrameReport report;
  report.k = kWarmUp;
  counter.on_frame(report);
  std::thread([] { delete new int(1); }).join();  // (the thread's own start allocates on this thread)
  const std::uint64_t before = news;
  delete new int(2);
  const Count count = counter.finish();
  EXPECT_EQ(count.news, before + 1);
  const std::size_t first = count.where.find("new (4 bytes)");
  EXPECT_NE(first, std::string::npos) << count.where;
  EXPECT_EQ(count.where.find("new (4 bytes)", first + 1), std::string::npos) << "the other thread's counted\n"
                                                                             << count.where;
}

INSTANTIATE_TEST_SUITE_P(EveryStyle, SteadyFrame, ::testing::ValuesIn(kStyles),
                         [](const ::testing::TestParamInfo<const char*>& info) { return std::string(info.param); });

// Two layers mixed half and half: both styles slice and draw every frame.
TEST_F(SteadyFrame, LiveWithLayerBCrossfadedAllocatesNothingOnTheMainThread) {
  app::SessionOptions o = live_options("mosaic");
  o.style_b = "voronoi";
  o.sets = {"mix.crossfade=0.5"};
  FrameCounter counter;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) { counter.on_frame(r); });
  expect_none(counter.finish(), result);
}

// In a window (under Xvfb, as the suite runs), with the control panel drawn
// over the picture every frame.
TEST_F(SteadyFrame, LiveInAWindowWithThePanelAllocatesNothingOnTheMainThread) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  app::SessionOptions o = live_options("mosaic");
  o.window = true;
  o.panel = true;
  o.fps = 25.0;
  o.width = 320;
  o.height = 240;
  FrameCounter counter;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) { counter.on_frame(r); });
  expect_none(counter.finish(), result);
}

// An installation's scene between its turns (one scene, longer than the run), paced and unpaced.
void expect_installation_allocates_nothing(bool paced, const std::filesystem::path& shaders) {
  app::InstallOptions options;
  options.window = false;
  options.paced = paced;
  options.frames = kWarmUp + kMeasured + 10;
  options.shader_dir = shaders.string();
  app::InstallConfig& c = options.config;
  c.width = 320;
  c.height = 240;
  c.fps = 25.0;
  app::SceneConfig scene;
  scene.input = "synth:ball";
  scene.style = "mosaic";
  scene.duration = 60.0;
  scene.name = "one";
  c.scenes.push_back(scene);
  FrameCounter counter;
  const app::InstallResult result = app::run_installation(options, [&](app::InstallFrame& frame) {
    app::FrameReport report;
    report.k = frame.k;
    counter.on_frame(report);
    if (report.quit) frame.quit = true;
  });
  app::SessionResult session;
  session.exit_code = result.exit_code;
  session.error = result.error;
  expect_none(counter.finish(), session);
}

TEST_F(SteadyFrame, InstallationPacedAllocatesNothingOnTheMainThread) {
  expect_installation_allocates_nothing(true, shaders());
}

TEST_F(SteadyFrame, InstallationUnpacedAllocatesNothingOnTheMainThread) {
  expect_installation_allocates_nothing(false, shaders());
}

// After a style switch (asked for at a warm-up frame, shown when the engine
// caught the new style up), counted from kWarmUp frames after it showed.
TEST_F(SteadyFrame, LiveAfterAStyleSwitchAllocatesNothingOnTheMainThread) {
  app::SessionOptions o = live_options("mosaic");
  o.frames = 3000;  // the switch shows when the engine is ready, whatever the machine's load
  app::Controls* controls = nullptr;
  FrameCounter counter;
  counter.start_at(-1);  // until the switch shows
  bool shown = false;
  const app::SessionResult result = app::run_live(
      o,
      [&](app::FrameReport& r) {
        if (r.k == 5) controls->act(controllers::ActionKind::style, -1.0, "voronoi");
        if (!shown && controls->presets().style() == "voronoi") {  // Controls::style_switched: it shows from this frame
          shown = true;
          counter.start_at(r.k + kWarmUp);
        }
        counter.on_frame(r);
      },
      [&](app::Controls& c) { controls = &c; });
  expect_none(counter.finish(), result);
}

// Everything a performance may record: the controls, the input frames, the output picture.
TEST_F(SteadyFrame, LiveRecordingControlsInputAndOutputAllocatesNothingOnTheMainThread) {
  app::SessionOptions o = live_options("mosaic");
  o.record_controls = (folder.path() / "controls.jsonl").string();
  o.record_input = (folder.path() / "input.mkv").string();
  o.record_output = (folder.path() / "output.mkv").string();
  FrameCounter counter;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) { counter.on_frame(r); });
  expect_none(counter.finish(), result);
}

// --heartbeat: rewritten every second (and systemd's watchdog pinged) from
// the frame loop, with nothing allocated.
TEST_F(SteadyFrame, LiveWithAHeartbeatAllocatesNothingOnTheMainThread) {
  app::SessionOptions o = live_options("mosaic");
  o.heartbeat = (folder.path() / "heartbeat").string();
  FrameCounter counter;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) { counter.on_frame(r); });
  expect_none(counter.finish(), result);
}

// A performer at work: a bound knob (MIDI CC) and an OSC address move every
// frame, an LFO pulses, and the analysis is drawn over the picture. (The
// first frame whose post.* values leave the identity allocates: the mixer
// makes its layer's picture then, and llvmpipe compiles the compositor's
// program at its first use. That is in the warm-up here.)
TEST_F(SteadyFrame, LiveWithControlsMovingEveryFrameAllocatesNothingOnTheMainThread) {
  app::SessionOptions o = live_options("mosaic");
  o.osc_port = 0;
  o.osc_feedback = {"127.0.0.1:9"};  // every change sent back (on the feedback's own thread)
  o.oscquery_port = 0;               // and copied for OSCQuery at each frame boundary
  o.lfos = {"mosaic.zoom=sine:0.2:1"};
  o.show = "analysis";
  app::Controls* controls = nullptr;
  controllers::ControlCounters counters;
  FrameCounter counter;
  const app::SessionResult result = app::run_live(
      o,
      [&](app::FrameReport& r) {
        controllers::DeviceEvent knob;  // CC 20, channel 1: bound to post.saturation
        knob.kind = controllers::DeviceKind::midi;
        knob.device.assign("cubism");
        knob.bytes[0] = 0xB0;
        knob.bytes[1] = 20;
        // Soft takeover: the knob takes over when it passes the value (1 of 0..3: CC 42), in the warm-up.
        knob.bytes[2] = static_cast<std::uint8_t>(30 + r.k % 40);
        knob.byte_count = 3;
        controls->inbox().push(knob);
        controllers::DeviceEvent osc;
        osc.kind = controllers::DeviceKind::osc;
        osc.address.assign("/cubism/mosaic/rotation");
        osc.arguments[0].type = 'f';
        osc.arguments[0].number = static_cast<double>(r.k % 100) / 100.0;
        osc.argument_count = 1;
        controls->inbox().push(osc);
        counters = controls->router().counters();
        counter.on_frame(r);
      },
      [&](app::Controls& c) { controls = &c; });
  expect_none(counter.finish(), result);
  EXPECT_GE(counters.midi, static_cast<std::uint64_t>(kWarmUp + kMeasured));  // one a frame
  EXPECT_LT(counters.held_for_pickup, counters.midi) << "the knob took over";
  EXPECT_EQ(counters.bad, 0u);
}

// --transport: the clip's speed moved every frame over OSC (reverse and
// forward), so the transport makes a decision every frame and the log
// writes it; a cue point set and jumped to now and then.
TEST_F(SteadyFrame, LiveUnderTheClipTransportDrivenEveryFrameAllocatesNothingOnTheMainThread) {
  app::SessionOptions o = live_options("mosaic");
  o.input = (test::recordings_folder() / "index-320x240.mp4").string();
  o.transport = true;
  o.record_controls = (folder.path() / "controls.jsonl").string();
  app::Controls* controls = nullptr;
  FrameCounter counter;
  const app::SessionResult result = app::run_live(
      o,
      [&](app::FrameReport& r) {
        controllers::DeviceEvent osc;
        osc.kind = controllers::DeviceKind::osc;
        osc.address.assign("/cubism/transport/speed");
        osc.arguments[0].type = 'f';
        osc.arguments[0].number = static_cast<double>(r.k % 9) / 8.0;  // -2 .. 2 of its range
        osc.argument_count = 1;
        controls->inbox().push(osc);
        if (r.k % 10 == 0) controls->act(controllers::ActionKind::cue_point, 1.0);
        if (r.k % 10 == 5) controls->act(controllers::ActionKind::jump, 1.0);
        counter.on_frame(r);
      },
      [&](app::Controls& c) { controls = &c; });
  expect_none(counter.finish(), result);
}

// An input bank (`live --input A --input B`): both inputs open and filling
// every frame, switched by OSC now and then (a cut, then a crossfade), in
// the measured frames too: its steady loop allocates nothing either.
TEST_F(SteadyFrame, LiveWithAnInputBankSwitchedByOscAllocatesNothingOnTheMainThread) {
  app::SessionOptions o = live_options("mosaic");
  o.input = "synth:ball";
  o.more_inputs = {"synth:index"};
  o.osc_port = 0;
  o.record_controls = (folder.path() / "controls.jsonl").string();
  app::Controls* controls = nullptr;
  FrameCounter counter;
  int switches_sent = 0;
  const app::SessionResult result = app::run_live(
      o,
      [&](app::FrameReport& r) {
        if (r.k % 12 == 6) {
          controllers::DeviceEvent osc;
          osc.kind = controllers::DeviceKind::osc;
          if (r.k % 24 == 6) {  // every other switch crossfades
            osc.address.assign("/cubism/mix/input_fade/raw");
            osc.arguments[0].type = 'f';
            osc.arguments[0].number = (r.k / 24) % 2 ? 0.2 : 0.0;
            osc.argument_count = 1;
            controls->inbox().push(osc);
          }
          osc.address.assign("/cubism/input");
          osc.arguments[0].type = 'i';
          osc.arguments[0].number = static_cast<double>(++switches_sent % 2);
          osc.argument_count = 1;
          controls->inbox().push(osc);
        }
        counter.on_frame(r);
      },
      [&](app::Controls& c) { controls = &c; });
  expect_none(counter.finish(), result);
  EXPECT_GE(result.stats.input_switches, 4) << "the bank switched";
}

// Frozen (from a warm-up frame on): the held time is sliced again and again.
TEST_F(SteadyFrame, LiveFrozenAllocatesNothingOnTheMainThread) {
  FrameCounter counter;
  const app::SessionResult result = app::run_live(live_options("mosaic"), [&](app::FrameReport& r) {
    if (r.k == kWarmUp / 2) r.freeze = true;
    counter.on_frame(r);
  });
  expect_none(counter.finish(), result);
}

// --output: two more windows (a projector pair, one mapped) and a recording
// of layer a, from the one loop, in a window under Xvfb.
TEST_F(SteadyFrame, LiveWithSeveralOutputsAllocatesNothingOnTheMainThread) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  app::SessionOptions o = live_options("mosaic");
  o.window = true;
  o.fps = 25.0;
  o.width = 320;
  o.height = 240;
  o.style_b = "voronoi";
  o.sets = {"mix.crossfade=0.5"};
  const std::filesystem::path mapping = folder.path() / "pin.toml";
  std::ofstream(mapping) << "[corner_pin]\ncorners = [[0.05, 0.0], [1.0, 0.05], [0.95, 1.0], [0.0, 0.95]]\n";
  o.outputs = {"view=left,overlap=0.1,window", "view=right,overlap=0.1,window,mapping=" + mapping.string(),
               "view=a,record=" + (folder.path() / "a.mkv").string()};
  FrameCounter counter;
  const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) { counter.on_frame(r); });
  expect_none(counter.finish(), result);
}

}  // namespace
}  // namespace cubism

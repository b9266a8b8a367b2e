// Ableton Link (`live --link`, controllers/link_tempo.hpp): a real
// ableton::Link object, never enabled (no test here lets Link discover peers
// on the network: each is a session of one). A tap and a MIDI clock set the
// session's tempo; a tempo and a phase committed to the session lead the
// tempo clock, and so the beats quantised switches wait for; `--link` on the
// command line runs with the tempo clock following the session.
#include <gtest/gtest.h>

#include <ableton/Link.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <vector>
#include <new>

#include <stdlib.h>

#include <nlohmann/json.hpp>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "controllers/control_log.hpp"
#include "app/input_bank.hpp"
#include "controllers/control_router.hpp"
#include "controllers/link_tempo.hpp"
#include "controllers/tempo.hpp"
#include "test_support.hpp"

// Allocations on the thread that asks for them counted (Link's own threads
// allocate as they please): the steady frame loop's update allocates nothing.
namespace {
thread_local bool counting_allocations = false;
thread_local int allocations = 0;
void* allocate(std::size_t bytes) {
  if (counting_allocations) ++allocations;
  if (void* p = std::malloc(bytes ? bytes : 1)) return p;
  throw std::bad_alloc();
}
void* allocate_aligned(std::size_t bytes, std::size_t alignment) {
  if (counting_allocations) ++allocations;
  void* p = nullptr;
  return posix_memalign(&p, alignment < sizeof(void*) ? sizeof(void*) : alignment, bytes ? bytes : 1) == 0 ? p : nullptr;
}
}  // namespace

// asio takes the memory of a handler posted from a thread not its own
// straight from aligned_alloc (asio/detail/memory.hpp): counted too.
extern "C" void* aligned_alloc(std::size_t alignment, std::size_t bytes) noexcept { return allocate_aligned(bytes, alignment); }

void* operator new(std::size_t bytes) { return allocate(bytes); }
void* operator new[](std::size_t bytes) { return allocate(bytes); }
void* operator new(std::size_t bytes, std::align_val_t a) {
  if (void* p = allocate_aligned(bytes, static_cast<std::size_t>(a))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t bytes, std::align_val_t a) { return operator new(bytes, a); }
// The nothrow forms too (llvmpipe's compiler uses them): else the
// sanitizer's own would allocate what the free() above releases.
void* operator new(std::size_t bytes, const std::nothrow_t&) noexcept {
  if (counting_allocations) ++allocations;
  return std::malloc(bytes ? bytes : 1);
}
void* operator new[](std::size_t bytes, const std::nothrow_t& tag) noexcept { return operator new(bytes, tag); }
void* operator new(std::size_t bytes, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate_aligned(bytes, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t bytes, std::align_val_t a, const std::nothrow_t& tag) noexcept {
  return operator new(bytes, a, tag);
}
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace cubism {
namespace {

using controllers::LinkTempo;
using controllers::Tempo;
using std::chrono::microseconds;

constexpr std::int64_t kMs = 1'000'000;
constexpr double kQuantum = LinkTempo::kQuantum;

// The Link clock's time of a steady-clock time, read as LinkTempo reads it
// (a reading whose two steady reads lie far apart is taken again).
microseconds link_time_of(ableton::Link& link, std::int64_t steady_ns) {
  for (;;) {
    const std::int64_t before = std::chrono::steady_clock::now().time_since_epoch().count();
    const std::int64_t link_ns = link.clock().micros().count() * 1000;
    const std::int64_t after = std::chrono::steady_clock::now().time_since_epoch().count();
    if (after - before < 100'000) return microseconds((steady_ns + link_ns - before / 2 - after / 2) / 1000);
  }
}

// Link hands a committed state to its own thread, which writes the session's
// tempo back into the state the next capture reads: a commit still on its way
// there can bring a superseded tempo back until the newer one arrives (live,
// for a moment at the time of the commit; a test stepping its own times
// seconds ahead would see its phase thrown far off). So every commit here
// changes the tempo, and before the next capture a test waits until Link's
// thread has taken that tempo (it says so through the tempo callback); the
// timeout is only there to end a broken run.
class SessionTempo {
 public:
  explicit SessionTempo(ableton::Link& link) {
    link.setTempoCallback([this](double bpm) {
      std::lock_guard lock(mutex_);
      bpm_ = bpm;
      changed_.notify_all();
    });
  }
  bool reached(double bpm) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(10), [&] { return std::abs(bpm_ - bpm) < 1e-6; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  double bpm_ = 0.0;
};

std::int64_t steady_now_ns() { return std::chrono::steady_clock::now().time_since_epoch().count(); }

TEST(LinkTempo, IsARealLinkSessionLeftOffTheNetwork) {
  LinkTempo session(120.0, false);
  EXPECT_FALSE(session.discovery());
  EXPECT_FALSE(session.link().isEnabled());
  EXPECT_EQ(session.peers(), 0u);
  EXPECT_DOUBLE_EQ(session.link().captureAppSessionState().tempo(), 120.0);
}

// The frame loop's update, once a frame with no tempo change (the steady
// show), allocates nothing: a capture of the session, the clocks read. A
// commit (after a tap or a MIDI clock changed the tempo) may.
TEST(LinkTempo, AFrameWithoutATempoChangeAllocatesNothing) {
  LinkTempo session(120.0, false);
  Tempo tempo;
  const std::int64_t start = steady_now_ns();
  session.update(tempo, start);
  allocations = 0;
  counting_allocations = true;
  for (int frame = 1; frame <= 200; ++frame) session.update(tempo, start + frame * 16 * kMs);
  counting_allocations = false;
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(tempo.source(), Tempo::Source::link);
  // A frame after a tap changed the tempo commits it, and the commit's hand-over
  // to Link's thread allocates (seen here, so the count above could fail).
  tempo.tap(start + 4000 * kMs);
  tempo.tap(start + 4500 * kMs);
  allocations = 0;
  counting_allocations = true;
  session.update(tempo, start + 4510 * kMs);
  counting_allocations = false;
  EXPECT_GT(allocations, 0);
}

// Taps 0.4 s apart: 150 BPM becomes the session's, and alone in the session
// the beat lands on the last tap, as it does without Link.
TEST(LinkTempo, TapsSetTheSessionsTempoAndLandItsBeat) {
  LinkTempo session(120.0, false);
  SessionTempo session_tempo(session.link());
  Tempo tempo;
  const microseconds link_zero(1'000'000'000);  // Link's time of steady time 0 in this test
  auto link_time = [&](std::int64_t ns) { return link_zero + microseconds(ns / 1000); };
  session.update(tempo, 0, link_time(0));
  EXPECT_EQ(tempo.source(), Tempo::Source::link);
  // A session beat that does not fall on the taps: the taps move it.
  {
    auto state = session.link().captureAppSessionState();
    state.setTempo(100.0, link_time(0));
    state.forceBeatAtTime(0.3, link_time(0), kQuantum);
    session.link().commitAppSessionState(state);
  }
  ASSERT_TRUE(session_tempo.reached(100.0));
  for (int i = 0; i < 4; ++i) {
    tempo.tap(1000 * kMs + i * 400 * kMs);
    session.update(tempo, 1000 * kMs + i * 400 * kMs + 10 * kMs, link_time(1000 * kMs + i * 400 * kMs + 10 * kMs));
    if (i == 1) {  // the second tap's tempo
      ASSERT_TRUE(session_tempo.reached(150.0));
    }
  }
  const std::int64_t last_tap = 1000 * kMs + 3 * 400 * kMs;
  const auto state = session.link().captureAppSessionState();
  EXPECT_NEAR(state.tempo(), 150.0, 1e-9);
  EXPECT_NEAR(tempo.bpm(), 150.0, 1e-9);
  EXPECT_EQ(tempo.source(), Tempo::Source::link) << "the session leads; the tap changed its tempo";
  const double beat_at_tap = state.beatAtTime(link_time(last_tap), kQuantum);
  // (Link keeps beats in millionths, and a beat's length in whole microseconds.)
  EXPECT_NEAR(beat_at_tap, std::round(beat_at_tap), 1e-5);
  EXPECT_NEAR(tempo.beats_at(last_tap), beat_at_tap, 1e-5);
  // Beats go on at the session's tempo: 10 ms after the tap is 1/40 of a beat at 150 BPM.
  EXPECT_NEAR(tempo.beats_at(last_tap + 10 * kMs) - tempo.beats_at(last_tap), 0.025, 1e-9);
}

// A MIDI clock (through the router, as a device's bytes) at 20 ms a pulse
// is 125 BPM: the session takes it; the pulses move neither the session's
// phase nor, under Link, the tempo clock's beat (start and stop neither).
TEST(LinkTempo, AMidiClockSetsTheSessionsTempoAndLeavesItsPhase) {
  live::ParamSet params;
  controllers::ControlRouter router(params);
  LinkTempo session(120.0, false);
  SessionTempo session_tempo(session.link());
  const microseconds link_zero(5'000'000'000);
  auto link_time = [&](std::int64_t ns) { return link_zero + microseconds(ns / 1000); };
  {
    auto state = session.link().captureAppSessionState();
    state.setTempo(100.0, link_time(0));
    state.forceBeatAtTime(2.0, link_time(0), kQuantum);
    session.link().commitAppSessionState(state);
  }
  ASSERT_TRUE(session_tempo.reached(100.0));
  session.update(router.tempo(), 0, link_time(0));
  auto midi = [](std::uint8_t byte) {
    controllers::DeviceEvent e;
    e.kind = controllers::DeviceKind::midi;
    e.device.assign("cubism");
    e.bytes[e.byte_count++] = byte;
    return e;
  };
  router.handle(midi(0xFA), -1, 1 * kMs);  // MIDI start: under Link the beat stays the session's
  for (int pulse = 1; pulse <= 48; ++pulse) {
    const std::int64_t at = pulse * 20 * kMs;
    router.handle(midi(0xF8), -1, at);
    if (pulse % 8 == 0) session.update(router.tempo(), at + kMs, link_time(at + kMs));  // a frame now and then
    if (pulse == 8) {
      ASSERT_TRUE(session_tempo.reached(125.0));
    }
  }
  router.handle(midi(0xFC), -1, 970 * kMs);  // MIDI stop: the session's clock runs on
  const std::int64_t now = 980 * kMs;
  session.update(router.tempo(), now, link_time(now));
  const auto state = session.link().captureAppSessionState();
  EXPECT_NEAR(state.tempo(), 125.0, 1e-6);
  EXPECT_NEAR(router.tempo().bpm(), 125.0, 1e-6);
  EXPECT_TRUE(router.tempo().running());
  EXPECT_NEAR(router.tempo().beats_at(now), state.beatAtTime(link_time(now), kQuantum), 1e-9);
  // Beat 2 at 0, 100 BPM until the frame after pulse 8 (161 ms), 125 BPM
  // since: the tempos give the beat, never the pulse count (48 pulses from
  // the start: beat 2).
  EXPECT_NEAR(router.tempo().beats_at(now), 2.0 + 0.161 * 100.0 / 60.0 + 0.819 * 125.0 / 60.0, 1e-4);
  // A pulse after the frame's update (on time: 20 ms after the last) leaves
  // the beat where the session has it until the next frame's update (the
  // frame loop reads a frame's beat before its controls are applied).
  router.handle(midi(0xF8), -1, now);
  EXPECT_NEAR(router.tempo().beats_at(now + 10 * kMs), state.beatAtTime(link_time(now + 10 * kMs), kQuantum), 1e-5);
}

// What the session says leads the tempo clock: a tempo and a phase
// committed to it are the clock's from the next update.
TEST(LinkTempo, TheTempoClockFollowsTheSessionsTempoAndPhase) {
  LinkTempo session(120.0, false);
  SessionTempo session_tempo(session.link());
  Tempo tempo;
  tempo.tap(0);
  tempo.tap(300 * kMs);  // 200 BPM by hand, before the session leads
  const microseconds link_zero(7'000'000'000);
  auto link_time = [&](std::int64_t ns) { return link_zero + microseconds(ns / 1000); };
  session.update(tempo, 400 * kMs, link_time(400 * kMs));
  ASSERT_TRUE(session_tempo.reached(200.0));
  {
    auto state = session.link().captureAppSessionState();
    state.setTempo(90.0, link_time(kMs * 1000));
    state.forceBeatAtTime(8.0, link_time(kMs * 1000), kQuantum);
    session.link().commitAppSessionState(state);
  }
  ASSERT_TRUE(session_tempo.reached(90.0));
  session.update(tempo, 1000 * kMs, link_time(1000 * kMs));
  EXPECT_DOUBLE_EQ(tempo.bpm(), 90.0);
  EXPECT_NEAR(tempo.beats_at(1000 * kMs), 8.0, 1e-5);
  EXPECT_NEAR(tempo.beats_at(2000 * kMs), 9.5, 1e-5);  // 1 s at 90 BPM
  // The LFOs read the same beats: a saw of a bar (beat 8 its downbeat) is 3/8 up at beat 9.5.
  const controllers::Lfo bar_saw{controllers::LfoShape::saw, 0.5, kQuantum};
  EXPECT_NEAR(bar_saw.value_at(tempo.beats_at(2000 * kMs)), -0.25, 1e-4);
  // Later, another tempo committed (as a peer's would arrive): followed, the phase kept.
  {
    auto state = session.link().captureAppSessionState();
    state.setTempo(140.0, link_time(3000 * kMs));
    session.link().commitAppSessionState(state);
  }
  ASSERT_TRUE(session_tempo.reached(140.0));
  session.update(tempo, 4000 * kMs, link_time(4000 * kMs));
  EXPECT_DOUBLE_EQ(tempo.bpm(), 140.0);
  // 2 s at 90 BPM to beat 11, then 1 s at 140 BPM.
  EXPECT_NEAR(tempo.beats_at(4000 * kMs), 11.0 + 140.0 / 60.0, 1e-4);
  EXPECT_EQ(tempo.source(), Tempo::Source::link);
  EXPECT_EQ(Tempo::stats_name(tempo.source()), "link");
  EXPECT_EQ(Tempo::display_name(tempo.source()), "Link");
}

// Through the run's controls (`live --link` starts the link there): taps
// change the session's tempo, and mix.quantize's bar and beat are the
// session's, whatever the tempo clock counted before.
TEST(LinkTempo, TheControlsTapIntoTheSessionAndQuantiseToItsBars) {
  live::ParamSet params;
  const app::BankParamIds ids = app::declare_bank_params(params);
  app::Controls controls(params);
  controls.quantize_by(ids.quantize);
  controls.start_link(false);
  ASSERT_NE(controls.link(), nullptr);
  ableton::Link& link = controls.link()->link();
  EXPECT_FALSE(link.isEnabled());
  SessionTempo session_tempo(link);

  // At 60 BPM, beat 1.5 now: the next bar is 2.5 s away.
  const std::int64_t start = steady_now_ns();
  auto at = [&](double seconds) { return start + static_cast<std::int64_t>(seconds * 1e9); };
  {
    auto state = link.captureAppSessionState();
    state.setTempo(60.0, link_time_of(link, start));
    state.forceBeatAtTime(1.5, link_time_of(link, start), kQuantum);
    link.commitAppSessionState(state);
  }
  ASSERT_TRUE(session_tempo.reached(60.0));
  ASSERT_EQ(params.set_text("mix.quantize=bar"), "");
  controls.act(controllers::ActionKind::style, -1.0, "voronoi");
  EXPECT_FALSE(controls.before_slice(0.0, at(0.0)).switch_style);  // beat 1.5: held to beat 4
  EXPECT_NEAR(controls.router().tempo().bpm(), 60.0, 1e-9);
  EXPECT_NEAR(std::fmod(controls.router().tempo().beats_at(at(0.0)), kQuantum), 1.5, 0.01);
  EXPECT_FALSE(controls.before_slice(1.0, at(2.3)).switch_style);  // beat 3.8
  const app::FrameActions on_the_bar = controls.before_slice(2.0, at(2.7));  // beat 4.2
  EXPECT_TRUE(on_the_bar.switch_style);
  EXPECT_EQ(on_the_bar.style.view(), "voronoi");
  ASSERT_EQ(params.set_text("mix.quantize=beat"), "");
  controls.act(controllers::ActionKind::style, -1.0, "mosaic");
  EXPECT_FALSE(controls.before_slice(3.0, at(2.8)).switch_style);  // beat 4.3: held to beat 5
  EXPECT_FALSE(controls.before_slice(4.0, at(3.3)).switch_style);  // beat 4.8
  EXPECT_TRUE(controls.before_slice(5.0, at(3.7)).switch_style);   // beat 5.2
  ASSERT_EQ(params.set_text("mix.quantize=off"), "");

  // Taps 0.5 s apart (the frames' times): 120 BPM, the session's from the frame after the last.
  for (int i = 0; i < 4; ++i) {
    controls.act(controllers::ActionKind::tap);
    controls.before_slice(6.0 + i, at(4.0 + 0.5 * i));
    if (i == 2) {  // the second tap's tempo, taken up this frame
      ASSERT_TRUE(session_tempo.reached(120.0));
    }
  }
  controls.before_slice(10.0, at(5.6));
  EXPECT_NEAR(link.captureAppSessionState().tempo(), 120.0, 1e-9);
  EXPECT_NEAR(controls.router().tempo().bpm(), 120.0, 1e-9);
  // Alone in the session, the last tap's time is a beat of it.
  const double beat_at_tap = link.captureAppSessionState().beatAtTime(link_time_of(link, at(5.5)), kQuantum);
  EXPECT_NEAR(beat_at_tap, std::round(beat_at_tap), 0.01);
}

std::vector<std::string> lines_of(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// While Link leads, each frame's tempo and beat count go into the control
// log ("tempo" lines); render replaying it, at its own clock's times (not
// live's), has the tempo clock follow them: the same tempo and beats at
// every frame, through a change of the session's tempo, so a replay's LFO
// swings as the live one did (its logged values left out of the log, it
// computes them again, and they are the live run's to the last bit).
TEST(LinkTempo, TheLogHoldsTheSessionsTempoAndPhaseAndAReplayFollowsThem) {
  test::TempFolder folder("link-log");
  const std::filesystem::path log = folder.path() / "controls.jsonl";
  live::ParamSet params;
  const live::ParamId x = params.add_real("test.x", 0.0, 1.0, 0.5, "", "swung by an LFO");
  app::Controls controls(params);
  ASSERT_EQ(controls.record(log), "");
  ASSERT_EQ(controls.add_lfo("test.x=saw:0.25:4"), "");
  controls.start_link(false);
  ableton::Link& link = controls.link()->link();
  SessionTempo session_tempo(link);
  const std::int64_t start = steady_now_ns();
  auto at = [&](double seconds) { return start + static_cast<std::int64_t>(seconds * 1e9); };
  {
    auto state = link.captureAppSessionState();
    state.setTempo(97.0, link_time_of(link, start));
    state.forceBeatAtTime(2.25, link_time_of(link, start), kQuantum);
    link.commitAppSessionState(state);
  }
  ASSERT_TRUE(session_tempo.reached(97.0));
  constexpr int kFrames = 24;
  std::vector<double> live_bpm, live_beats, live_x;
  for (int k = 0; k < kFrames; ++k) {
    if (k == 12) {  // a peer (here: the test) changes the session's tempo
      auto state = link.captureAppSessionState();
      state.setTempo(133.0, link_time_of(link, at(0.5)));
      link.commitAppSessionState(state);
      ASSERT_TRUE(session_tempo.reached(133.0));
    }
    const std::int64_t now = at(0.04 * k + 0.007 * (k % 3));  // frames as live's come: not evenly
    controls.before_slice(static_cast<double>(k), now);
    live_bpm.push_back(controls.router().tempo().bpm());
    live_beats.push_back(controls.router().tempo().beats_at(now));
    live_x.push_back(params.value(x));
  }
  controls.finish();
  EXPECT_NEAR(live_bpm.front(), 97.0, 1e-9);
  EXPECT_NEAR(live_bpm.back(), 133.0, 1e-9);

  // One tempo line a frame, after which the LFO's change; the replayed log leaves the LFO's changes out.
  const std::filesystem::path tempo_only = folder.path() / "tempo-only.jsonl";
  int tempo_lines = 0;
  {
    std::ofstream out(tempo_only);
    for (const std::string& line : lines_of(log)) {
      if (line.find("\"source\": \"tempo\"") != std::string::npos) {
        ++tempo_lines;
        out << line << "\n";
      } else {
        EXPECT_NE(line.find("\"name\": \"test.x\""), std::string::npos) << line;
      }
    }
  }
  EXPECT_EQ(tempo_lines, kFrames);
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(tempo_only, params, events), "");
  ASSERT_EQ(events.size(), static_cast<std::size_t>(kFrames));
  for (int k = 0; k < kFrames; ++k) {
    EXPECT_EQ(events[k].kind, controllers::LoggedKind::tempo);
    EXPECT_EQ(events[k].bpm, live_bpm[k]) << "frame " << k;
    EXPECT_EQ(events[k].beats, live_beats[k]) << "frame " << k;
  }

  live::ParamSet replayed_params;
  const live::ParamId replayed_x = replayed_params.add_real("test.x", 0.0, 1.0, 0.5, "", "swung by an LFO");
  app::Controls replay(replayed_params);
  ASSERT_EQ(replay.add_lfo("test.x=saw:0.25:4"), "");
  ASSERT_EQ(replay.replay(tempo_only), "");
  for (int k = 0; k < kFrames; ++k) {
    const std::int64_t render_now = static_cast<std::int64_t>(k / 25.0 * 1e9);  // render's clock: t at 25 fps
    replay.before_slice(static_cast<double>(k), render_now);
    EXPECT_EQ(replay.router().tempo().bpm(), live_bpm[k]) << "frame " << k;
    EXPECT_EQ(replay.router().tempo().beats_at(render_now), live_beats[k]) << "frame " << k;
    EXPECT_EQ(replayed_params.value(replayed_x), live_x[k]) << "frame " << k;
  }
  EXPECT_NE(live_x[3], live_x[9]) << "the LFO swings (else the test shows nothing)";

  // A tempo line that is not one is its line's one message.
  const std::filesystem::path bad = folder.path() / "bad.jsonl";
  std::ofstream(bad) << R"({"t": 1.0, "source": "tempo", "bpm": 0.0, "beats": 3.0})" << "\n";
  EXPECT_EQ(controllers::read_control_log(bad, params, events), bad.string() + ":1: missing \"bpm\" (a tempo, 1 .. 1000)");
  std::ofstream(bad) << R"({"t": 1.0, "source": "tempo", "bpm": 120.0, "beats": 3.0, "clock": "midi"})" << "\n";
  EXPECT_EQ(controllers::read_control_log(bad, params, events), bad.string() + ":1: \"clock\" must be \"link\" or \"audio\"");
}

// The tempo heard (--tempo audio) leads as Link does; its lines say so
// ("clock": "audio"), and the replay's tempo clock names the same source.
TEST(LinkTempo, ALineOfTheTempoHeardReplaysAsTheTempoHeard) {
  test::TempFolder folder("heard-log");
  const std::filesystem::path log = folder.path() / "heard.jsonl";
  live::ParamSet params;
  {
    app::Controls controls(params);
    ASSERT_EQ(controls.record(log), "");
    controls.router().tempo().follow(0, 120.0, 0.0, controllers::Tempo::Source::audio);
    controls.before_slice(0.0, 0);
    controls.router().tempo().follow(0, 124.0, 2.0);  // Link's
    controls.before_slice(1.0, 40'000'000);
    controls.finish();
  }
  const std::vector<std::string> lines = lines_of(log);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].find("\"clock\": \"audio\""), std::string::npos) << lines[0];
  EXPECT_EQ(lines[1].find("\"clock\""), std::string::npos) << lines[1];

  live::ParamSet replayed_params;
  app::Controls replay(replayed_params);
  ASSERT_EQ(replay.replay(log), "");
  replay.before_slice(0.0, 0);
  EXPECT_EQ(replay.router().tempo().source(), controllers::Tempo::Source::audio);
  EXPECT_EQ(replay.router().tempo().bpm(), 120.0);
  replay.before_slice(1.0, 40'000'000);
  EXPECT_EQ(replay.router().tempo().source(), controllers::Tempo::Source::link);
  EXPECT_EQ(replay.router().tempo().bpm(), 124.0);
}

controllers::DeviceEvent midi_start(std::int64_t arrival_ns) {
  controllers::DeviceEvent e;
  e.kind = controllers::DeviceKind::midi;
  e.device.assign("cubism");
  e.bytes[e.byte_count++] = 0xFA;
  e.arrival_ns = arrival_ns;
  return e;
}

// An input bank's switch quantised to the bar (mix.quantize=bar) waits at
// most a bar, as style switches do (Controls::quantize): the beat count
// going back under it (a MIDI start counts from 0 again; Link joining a
// session renumbers the beats) lets it through at once instead of holding
// it until the count comes back to its bar, here some 2000 beats away.
TEST(LinkTempo, AQuantisedInputSwitchWaitsAtMostABarWhenTheBeatsGoBack) {
  app::SessionOptions o;
  o.input = "synth:index?fps=25&size=160x120";
  o.more_inputs = {"synth:ball?size=160x120"};
  o.quantize = "bar";
  o.window = false;
  o.fps = 25.0;
  o.frames = 40;
  o.lookahead = 4;
  o.past = 4;
  o.osc_port = -1;
  o.midi = false;
  o.panel = false;
  o.presets_folder = "/nonexistent";
  app::Controls* controls = nullptr;
  std::vector<int> shown;
  controllers::DeviceEvent take;
  take.kind = controllers::DeviceKind::osc;
  take.address.assign("/cubism/input");
  take.arguments[0].type = 'f';
  take.arguments[0].number = 1.0;
  take.argument_count = 1;
  const app::SessionResult result = app::run_live(
      o,
      [&](app::FrameReport& report) {
        shown.push_back(report.input);
        // The count at some 2000 beats (a MIDI start 1000 s ago at 120 BPM), then back to 0 as the switch is asked for.
        if (report.k == 2) controls->inbox().push(midi_start(steady_now_ns() - 1000'000 * kMs));
        if (report.k == 10) {
          controls->inbox().push(midi_start(0));
          controls->inbox().push(take);
        }
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(shown.size(), 40u);
  EXPECT_EQ(result.stats.input_switches, 1);
  const auto first = std::find(shown.begin(), shown.end(), 1);
  ASSERT_NE(first, shown.end()) << "the switch still waits for beat ~2004";
  // Asked in frame 11 (with the count before the MIDI start: its bar some
  // 2000 beats ahead of the count from frame 12 on): through in frame 12.
  EXPECT_LE(first - shown.begin(), 13);
  EXPECT_GE(first - shown.begin(), 11);
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// `cubism live --link` runs with the tempo clock following the session (the
// stats say so); without it the tempo is the default one. CUBISM_LINK_OFFLINE
// keeps the session off the network. Needs an X server (make test starts Xvfb).
TEST(LinkTempo, LiveDashDashLinkFollowsTheSession) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  ASSERT_EQ(setenv("CUBISM_LINK_OFFLINE", "1", 1), 0);
  test::TempFolder folder("link");
  const std::filesystem::path linked = folder.path() / "linked.json", plain = folder.path() / "plain.json";
  const std::string live = "live -v --input synth:ball --frames 8 --lookahead 2 --no-midi --osc-port -1 --stats ";
  const test::CommandResult with_link = test::run_cubism(live + linked.string() + " --link");
  ASSERT_EQ(with_link.status, 0) << with_link.output;
  EXPECT_NE(with_link.output.find("Link: a session of one"), std::string::npos) << with_link.output;
  EXPECT_EQ(nlohmann::json::parse(read_text(linked)).value("tempo_source", ""), "link");
  const test::CommandResult without = test::run_cubism(live + plain.string());
  ASSERT_EQ(without.status, 0) << without.output;
  EXPECT_EQ(without.output.find("Link:"), std::string::npos) << without.output;
  EXPECT_EQ(nlohmann::json::parse(read_text(plain)).value("tempo_source", ""), "none");
  const test::CommandResult help = test::run_cubism("live --help");
  EXPECT_NE(help.output.find("--link"), std::string::npos) << help.output;
}

}  // namespace
}  // namespace cubism

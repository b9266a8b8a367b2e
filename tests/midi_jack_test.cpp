// MIDI end to end through a real JACK server (started by the ctest fixture,
// or by this binary when run alone; tests/jack_server.sh): an RtMidi output
// port sends to the instrument's virtual input port, and the frame loop's
// side of the controls (Controls::before_slice) turns what arrives into
// parameter changes.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include <unistd.h>

#include <RtMidi.h>

#include "app/controls.hpp"
#include "controllers/bindings.hpp"
#include "jack_client.hpp"
#include "live/style.hpp"

namespace cubism {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::int64_t now_ns() { return test::steady_now_ns(); }

// The fixture's server, or this binary's own when run alone.
[[maybe_unused]] ::testing::Environment* const jack_server = ::testing::AddGlobalTestEnvironment(new test::JackServer);

struct MidiOverJack : ::testing::Test {
  void SetUp() override {
    style->declare(params);
    controls = std::make_unique<app::Controls>(params);
    const std::string error = controls->start_midi("jack", port, "none");
    ASSERT_EQ(error, "") << "the fixture's JACK server should be running";
    out = std::make_unique<RtMidiOut>(RtMidi::UNIX_JACK, "cubism-test-sender");
    ASSERT_TRUE(test::open_port_onto(*out, port, "out"))
        << "the virtual port " << port << " is not visible to other JACK clients";
    std::this_thread::sleep_for(50ms);  // the connection settles
  }
  void TearDown() override {
    out.reset();
    if (controls) controls->finish();
  }

  void bind(const std::string& toml) {
    controllers::Bindings bindings;
    ASSERT_EQ(controllers::parse_bindings(toml, "test.toml", bindings), "");
    ASSERT_EQ(controls->router().set_bindings(bindings), "");
  }
  void send(std::initializer_list<unsigned char> bytes) {
    std::vector<unsigned char> message(bytes);
    out->sendMessage(&message);
  }
  // Runs frames (before_slice) until `done` holds or 5 s pass; returns whether it held.
  template <typename F>
  bool frames_until(F&& done) {
    const auto deadline = Clock::now() + 5s;
    while (Clock::now() < deadline) {
      last_actions = controls->before_slice(t, now_ns());
      t += 1.0;
      if (done()) return true;
      std::this_thread::sleep_for(2ms);
    }
    return false;
  }
  void run_frames(int n) {
    for (int i = 0; i < n; ++i, t += 1.0) {
      last_actions = controls->before_slice(t, now_ns());
      std::this_thread::sleep_for(2ms);
    }
  }
  live::ParamId id(const char* name) const { return *params.find(name); }

  const std::string port = "cubism-test";
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  std::unique_ptr<app::Controls> controls;
  std::unique_ptr<RtMidiOut> out;
  app::FrameActions last_actions;
  double t = 0.0;
};

TEST_F(MidiOverJack, SevenAndFourteenBitControlChangesMoveTheirParameters) {
  bind("[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"mosaic.rotation\"\npickup = false\n"
       "[[binding]]\nmidi = \"cc\"\nnumber = 1\nbits = 14\nparam = \"mosaic.zoom\"\npickup = false\n");
  const live::ParamId rotation = id("mosaic.rotation"), zoom = id("mosaic.zoom");
  send({0xB0, 20, 127});
  ASSERT_TRUE(frames_until([&] { return params.value(rotation) == params.spec(rotation).max; }))
      << "rotation is " << params.value(rotation);
  // 14 bits: MSB 64, LSB 0 is exactly the middle of 0..16383 (8192).
  send({0xB0, 1, 64});
  send({0xB0, 33, 0});
  const double middle = params.from_unit(zoom, 8192.0 / 16383.0);
  ASSERT_TRUE(frames_until([&] { return std::abs(params.value(zoom) - middle) < 1e-9; }))
      << "zoom is " << params.value(zoom) << ", expected " << middle;
  // A finer step moves it by one LSB's worth, which 7 bits could not say.
  send({0xB0, 33, 1});
  const double step = params.from_unit(zoom, 8193.0 / 16383.0);
  ASSERT_TRUE(frames_until([&] { return std::abs(params.value(zoom) - step) < 1e-9; }));
  EXPECT_NE(step, middle);
}

TEST_F(MidiOverJack, NotesPitchBendAndProgramChange) {
  bind("[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"freeze\"\n"
       "[[binding]]\nmidi = \"pitch_bend\"\nparam = \"mosaic.offset_x\"\npickup = false\n"
       "[[binding]]\nmidi = \"program\"\nparam = \"mosaic.grid_x\"\npickup = false\n");
  send({0x90, 36, 100});
  ASSERT_TRUE(frames_until([&] { return last_actions.toggle_freeze; })) << "the pad freezes";
  send({0x80, 36, 0});  // note off: no second action
  send({0xE0, 0x7F, 0x7F});  // pitch bend all the way up
  const live::ParamId offset = id("mosaic.offset_x");
  ASSERT_TRUE(frames_until([&] { return params.value(offset) == params.spec(offset).max; }));
  EXPECT_FALSE(last_actions.toggle_freeze);
  const live::ParamId grid = id("mosaic.grid_x");
  send({0xC0, 0});
  ASSERT_TRUE(frames_until([&] { return params.value(grid) == params.spec(grid).min; }));
}

TEST_F(MidiOverJack, ClockSetsTheTempo) {
  // 150 BPM: 24 pulses a beat, 16.7 ms apart, two beats after a start.
  send({0xFA});
  for (int i = 0; i < 48; ++i) {
    send({0xF8});
    std::this_thread::sleep_for(std::chrono::microseconds(16667));
  }
  // JACK may lose a few of a sender's messages on a loaded machine; the
  // tempo is a mean of intervals, so most of the 49 are enough.
  ASSERT_TRUE(frames_until([&] {
    return controls->router().tempo().source() == controllers::Tempo::Source::midi_clock &&
           controls->router().counters().midi >= 44;
  }));
  run_frames(20);  // the rest, if they come
  EXPECT_NEAR(controls->router().tempo().bpm(), 150.0, 12.0) << "JACK delivers per period (5 ms): jitter averages out";
  send({0xFC});
  ASSERT_TRUE(frames_until([&] { return !controls->router().tempo().running(); })) << "stop halts the beat";
}

TEST_F(MidiOverJack, LearnBindsTheNextControlMoved) {
  const live::ParamId rotation = id("mosaic.rotation");
  controls->router().learn(rotation);
  send({0xB3, 42, 10});  // channel 4, CC 42
  ASSERT_TRUE(frames_until([&] { return !controls->router().learning(); }));
  const auto& list = controls->router().bindings().list;
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0].param, "mosaic.rotation");
  EXPECT_EQ(list[0].number, 42);
  EXPECT_EQ(list[0].channel, 3);
  // Now bound: the knob moves the parameter (once it picks it up).
  send({0xB3, 42, 127});
  ASSERT_TRUE(frames_until([&] { return params.value(rotation) == params.spec(rotation).max; }));
}

TEST_F(MidiOverJack, SoftTakeoverHoldsUntilTheKnobPassesTheValue) {
  bind("[[binding]]\nmidi = \"cc\"\nnumber = 7\nparam = \"mosaic.rotation\"\n");  // pickup on
  const live::ParamId rotation = id("mosaic.rotation");
  const double start = params.value(rotation);  // the middle of its range
  ASSERT_NEAR(params.to_unit(rotation, start), 0.5, 1e-9);
  for (int v : {10, 20, 30, 40}) send({0xB0, 7, static_cast<unsigned char>(v)});
  ASSERT_TRUE(frames_until([&] { return controls->router().counters().midi >= 4; }));
  run_frames(10);
  EXPECT_EQ(params.value(rotation), start) << "below the value: held";
  EXPECT_GE(controls->router().counters().held_for_pickup, 4u);
  send({0xB0, 7, 70});  // crossed 0.5 on the way to 0.55: picked up
  ASSERT_TRUE(frames_until([&] { return params.value(rotation) != start; }));
  EXPECT_NEAR(params.to_unit(rotation, params.value(rotation)), 70.0 / 127.0, 1e-9);
}

TEST_F(MidiOverJack, AFloodCoalescesAndTheFrameLoopKeepsItsRate) {
  bind("[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"mosaic.rotation\"\npickup = false\n");
  const live::ParamId rotation = id("mosaic.rotation");
  // 10,000 CCs in about a second from a sender thread, while the frame loop runs at 60 fps.
  std::atomic<bool> sent{false};
  std::thread sender([&] {
    for (int i = 0; i < 10000; ++i) {
      send({0xB0, 20, static_cast<unsigned char>(i % 127)});
      if (i % 10 == 9) std::this_thread::sleep_for(1ms);
    }
    std::this_thread::sleep_for(20ms);  // JACK's buffers drain, then the last word
    send({0xB0, 20, 127});
    sent.store(true);
  });
  const auto period = std::chrono::microseconds(16667);
  auto next = Clock::now() + period;
  int frames = 0;
  double worst_ms = 0.0;
  const auto start = Clock::now();
  while (!sent.load() && Clock::now() - start < 10s) {
    const auto begin = Clock::now();
    controls->before_slice(t, now_ns());
    t += 1.0;
    worst_ms = std::max(worst_ms, std::chrono::duration<double, std::milli>(Clock::now() - begin).count());
    ++frames;
    std::this_thread::sleep_until(next);
    next += period;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  sender.join();
  frames_until([&] { return params.value(rotation) == params.spec(rotation).max; });
  // JACK itself may drop a few of a sender's messages when the machine is
  // loaded (its port buffers are per cycle); none may be lost on our side.
  EXPECT_GE(controls->router().counters().midi, 9500u) << "the flood arrived";
  EXPECT_EQ(controls->inbox().dropped(), 0u) << "the inbox kept up";
  EXPECT_EQ(params.value(rotation), params.spec(rotation).max) << "the last value wins";
  EXPECT_GT(controls->router().counters().coalesced, 9000u) << "a frame applies one value per parameter";
  EXPECT_GE(frames, static_cast<int>(0.8 * 60.0 * (seconds - 0.2))) << "the frame loop kept its rate";
  EXPECT_LT(worst_ms, 16.0) << "draining a frame's worth of MIDI took longer than a frame";
}

// Frames until `id` is `value` (5 s at most): whether it got there.
bool frames_until_value(app::Controls& controls, live::ParamSet& params, live::ParamId id, double value, double& t) {
  for (const auto deadline = Clock::now() + 5s; Clock::now() < deadline; t += 1.0) {
    controls.before_slice(t, now_ns());
    if (params.value(id) == value) return true;
    std::this_thread::sleep_for(5ms);
  }
  return false;
}

TEST(MidiPorts, APortThatVanishesAndComesBackIsReconnected) {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  style->declare(params);
  app::Controls controls(params);
  // A "hardware" port: another client's output, which the instrument connects to by a name fragment.
  auto device = std::make_unique<RtMidiOut>(RtMidi::UNIX_JACK, "fake-keyboard");
  device->openVirtualPort("keys");
  ASSERT_EQ(controls.start_midi("jack", "cubism-rescan", "fake-keyboard"), "");
  std::vector<unsigned char> cc{0xB0, 20, 1};
  double t = 0.0;
  auto received_within = [&](std::chrono::seconds limit) {
    const std::uint64_t before = controls.router().counters().midi;
    const auto deadline = Clock::now() + limit;
    while (Clock::now() < deadline) {
      device->sendMessage(&cc);
      controls.before_slice(t, now_ns());
      t += 1.0;
      if (controls.router().counters().midi > before) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  };
  ASSERT_TRUE(received_within(5s)) << "connected to the device's port";
  bool named = false;
  controls.router().for_each_monitor_line([&](std::string_view line) {
    named |= line.find("fake-keyboard") != std::string_view::npos;
  });
  EXPECT_TRUE(named) << "the monitor names the port an event came from";
  device.reset();  // unplugged
  std::this_thread::sleep_for(1500ms);  // the watcher notices
  device = std::make_unique<RtMidiOut>(RtMidi::UNIX_JACK, "fake-keyboard");
  device->openVirtualPort("keys");  // plugged in again
  EXPECT_TRUE(received_within(5s)) << "reconnected after the port came back";
  controls.finish();
}

// Fault injection: a controller port floods (5,000 control changes as fast
// as JACK takes them) and then vanishes in the middle of it. Frames go on
// all the while, what arrived moved the parameter (never past its range),
// and once the port is back its messages arrive again.
TEST(MidiPorts, APortThatFloodsThenVanishesLeavesTheFramesGoingAndIsReconnected) {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  style->declare(params);
  app::Controls controls(params);
  controllers::Bindings bindings;
  ASSERT_EQ(controllers::parse_bindings("[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"mosaic.rotation\"\n"
                                        "pickup = false\n", "flood.toml", bindings), "");
  ASSERT_EQ(controls.router().set_bindings(bindings), "");
  const live::ParamId rotation = *params.find("mosaic.rotation");
  auto device = std::make_unique<RtMidiOut>(RtMidi::UNIX_JACK, "flooding-keyboard");
  device->openVirtualPort("keys");
  ASSERT_EQ(controls.start_midi("jack", "cubism-flood", "flooding-keyboard"), "");
  double t = 0.0;
  std::int64_t frames = 0;
  auto frame = [&] {
    controls.before_slice(t, now_ns());
    t += 1.0;
    ++frames;
    const double value = params.value(rotation);
    EXPECT_TRUE(value >= params.spec(rotation).min && value <= params.spec(rotation).max) << value;
  };
  std::vector<unsigned char> cc{0xB0, 20, 1};
  std::uint64_t sent = 0;
  auto received_within = [&](std::chrono::seconds limit) {
    const std::uint64_t before = controls.router().counters().midi;
    for (const auto deadline = Clock::now() + limit; Clock::now() < deadline;) {
      device->sendMessage(&cc);
      ++sent;
      frame();
      if (controls.router().counters().midi > before) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  };
  ASSERT_TRUE(received_within(5s)) << "connected to the device's port";
  // The flood, a frame every 100 messages; then the port is gone mid-flood.
  const std::uint64_t before_flood = controls.router().counters().midi;
  for (int i = 0; i < 5000; ++i) {
    cc[2] = static_cast<unsigned char>(i % 128);
    device->sendMessage(&cc);
    ++sent;
    if (i % 100 == 0) frame();
  }
  device.reset();  // unplugged, with messages still on their way
  const std::int64_t frames_before = frames;
  for (const auto until = Clock::now() + 1500ms; Clock::now() < until;) {  // the watcher notices
    frame();
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_GT(frames, frames_before + 10) << "the frames went on after the port vanished";
  const std::uint64_t flooded = controls.router().counters().midi - before_flood;
  EXPECT_GT(flooded, 0u) << "the flood arrived";
  EXPECT_LE(controls.router().counters().midi, sent) << "nothing counted twice";
  device = std::make_unique<RtMidiOut>(RtMidi::UNIX_JACK, "flooding-keyboard");
  device->openVirtualPort("keys");  // plugged in again
  cc[2] = 127;
  EXPECT_TRUE(received_within(5s)) << "reconnected after the port came back";
  EXPECT_TRUE(frames_until_value(controls, params, rotation, params.spec(rotation).max, t));
  controls.finish();
}

}  // namespace
}  // namespace cubism

// The clip transport (capture/clip_transport.hpp), read back from pixels:
// the index clip (recordings/index-320x240.mp4, 100 frames, each carrying
// its own number) played in reverse, at half and double speed, within loop
// points, from cue points; and a live show whose transport is driven while
// it plays, replayed by render from its control log frame for frame, and
// rendered again at whole times, where each picture shows the clip frame
// the logged decisions say cube frame k plays.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "app/controls.hpp"
#include "app/deck.hpp"
#include "app/session.hpp"
#include "capture/clip_transport.hpp"
#include "controllers/bindings.hpp"
#include "controllers/control_log.hpp"
#include "live/all_params.hpp"
#include "live/transport_params.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

constexpr std::int64_t kClipFrames = 100;

std::string index_clip() { return (test::recordings_folder() / "index-320x240.mp4").string(); }

// The index clip behind a transport, decoded whole, unpaced.
struct Player {
  std::shared_ptr<capture::ClipTransport> transport = std::make_shared<capture::ClipTransport>();
  std::unique_ptr<capture::TransportSource> source;
  capture::TransportRequest request;

  Player() {
    source = std::make_unique<capture::TransportSource>(test::open_source(index_clip(), false), transport, false);
    const std::string error = source->open();
    EXPECT_EQ(error, "");
    EXPECT_EQ(source->clip_frames(), kClipFrames);
    transport->request(request);
  }
  void ask() { transport->request(request); }
  // The clip frames the next `count` cube frames show, read off their pixels.
  std::vector<std::int64_t> play(int count) {
    std::vector<std::int64_t> shown;
    for (int i = 0; i < count; ++i) {
      capture::NextResult next = source->next(std::chrono::milliseconds(1000));
      EXPECT_EQ(next.status, capture::NextStatus::frame);
      if (next.status != capture::NextStatus::frame) break;
      EXPECT_EQ(next.frame.index, next_cube_frame++) << "the cube frames are numbered in the order played";
      const capture::IndexReading reading = test::read_index(*next.frame.pixels);
      EXPECT_TRUE(reading.ok);
      shown.push_back(reading.rounded);
    }
    return shown;
  }
  std::int64_t next_cube_frame = 0;
};

std::vector<std::int64_t> run_of(std::int64_t from, int count, int step) {
  std::vector<std::int64_t> frames;
  for (int i = 0; i < count; ++i) frames.push_back(((from + i * step) % kClipFrames + kClipFrames) % kClipFrames);
  return frames;
}

TEST(ClipTransport, AtSpeedOneTheClipPlaysInOrderAndLoops) {
  Player player;
  EXPECT_EQ(player.play(104), run_of(0, 104, 1));
}

TEST(ClipTransport, InReverseTheFramesComeBackwardsAndWrapToTheEnd) {
  Player player;
  player.play(10);  // 0 .. 9
  player.request.speed = -1.0;
  player.ask();
  EXPECT_EQ(player.play(14), run_of(10, 14, -1));  // 10, 9, ..., 0, 99, 98, 97
}

TEST(ClipTransport, AtHalfSpeedEachClipFrameIsRepeatedAtDoubleSpeedEveryOtherIsSkipped) {
  Player player;
  player.request.speed = 0.5;
  player.ask();
  EXPECT_EQ(player.play(8), (std::vector<std::int64_t>{0, 0, 1, 1, 2, 2, 3, 3}));
  player.request.speed = 2.0;
  player.ask();
  EXPECT_EQ(player.play(5), (std::vector<std::int64_t>{4, 6, 8, 10, 12}));
  player.request.speed = -0.5;
  player.ask();
  EXPECT_EQ(player.play(4), (std::vector<std::int64_t>{14, 13, 13, 12}));
}

TEST(ClipTransport, WithinTheLoopPointsThePlayWrapsFromOutToInAndBack) {
  Player player;
  // 0.2 and 0.3 of a 100-frame clip: frames round(19.8) = 20 through round(29.7) = 30.
  player.request.loop_in = 0.2;
  player.request.loop_out = 0.3;
  player.ask();
  const std::vector<std::int64_t> shown = player.play(15);
  // Frame 0 is moved into the loop by whole loop lengths: 0 -> 22 (0 - 20 = -20 = 2 mod 11).
  ASSERT_EQ(shown.size(), 15u);
  EXPECT_EQ(shown[0], 22);
  for (std::size_t i = 1; i < shown.size(); ++i) EXPECT_EQ(shown[i], shown[i - 1] == 30 ? 20 : shown[i - 1] + 1) << i;
  // Backwards, the loop's in point wraps to its out point.
  player.request.speed = -1.0;
  player.request.restarts++;  // reverse: restart at the out point
  player.ask();
  EXPECT_EQ(player.play(13), (std::vector<std::int64_t>{30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 30, 29}));
}

TEST(ClipTransport, ACuePointSetWhilePlayingIsJumpedBackTo) {
  Player player;
  player.play(37);  // 0 .. 36
  player.request.cue_sets++;
  player.request.set_cue = 3;
  player.ask();
  EXPECT_EQ(player.play(5), (std::vector<std::int64_t>{37, 38, 39, 40, 41}));
  player.request.jumps++;
  player.request.jump_cue = 3;
  player.ask();
  EXPECT_EQ(player.play(3), (std::vector<std::int64_t>{37, 38, 39}));
  // A cue never set is no jump.
  player.request.jumps++;
  player.request.jump_cue = 5;
  player.ask();
  EXPECT_EQ(player.play(2), (std::vector<std::int64_t>{40, 41}));
}

TEST(ClipTransport, PausedTheFrameHoldsScrubbedThePositionMoves) {
  Player player;
  player.play(5);
  player.request.playing = false;
  player.ask();
  EXPECT_EQ(player.play(4), (std::vector<std::int64_t>{5, 5, 5, 5}));
  player.request.seeks++;
  player.request.seek_to = 0.5;  // of frames 0 .. 99: 49.5, shown as 49
  player.ask();
  EXPECT_EQ(player.play(2), (std::vector<std::int64_t>{49, 49}));
  player.request.playing = true;
  player.ask();
  EXPECT_EQ(player.play(3), (std::vector<std::int64_t>{49, 50, 51}));
}

TEST(ClipTransport, FollowingTheDecisionsOfARunPlaysTheSameFrames) {
  Player live;
  std::vector<std::int64_t> shown = live.play(20);
  live.request.speed = -0.5;
  live.ask();
  for (std::int64_t f : live.play(20)) shown.push_back(f);
  live.request.speed = 2.0;
  live.request.loop_in = 0.5;
  live.ask();
  for (std::int64_t f : live.play(40)) shown.push_back(f);
  std::vector<capture::TransportDecision> decisions;
  capture::TransportDecision d;
  while (live.transport->take_decision(d)) decisions.push_back(d);
  ASSERT_EQ(decisions.size(), 3u);  // frame 0, and each change
  EXPECT_EQ(decisions[0].frame, 0);
  EXPECT_EQ(decisions[1].frame, 20);
  EXPECT_EQ(decisions[2].frame, 40);

  Player replay;
  replay.transport->follow(decisions);
  replay.request.speed = 1.5;  // requests are ignored while following
  replay.ask();
  EXPECT_EQ(replay.play(80), shown);
}

TEST(ClipTransport, AClipLongerThanTheMemoryLimitIsOneLineNamingIt) {
  auto transport = std::make_shared<capture::ClipTransport>();
  capture::TransportSource source(test::open_source(index_clip(), false), transport, false, 320 * 240 * 3 * 10);
  const std::string error = source.open();
  EXPECT_NE(error.find("index-320x240.mp4: too long for --transport"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
  // An endless input is refused at once, not decoded until the memory runs out.
  capture::TransportSource endless(test::open_source("synth:index", false), transport, false);
  EXPECT_EQ(endless.open(), "synth:index: --transport plays a clip (a file, or synth:NAME?frames=N), not an endless input");
  // A synthetic clip with an end plays.
  capture::TransportSource finite(test::open_source("synth:index?frames=12", false), transport, false);
  EXPECT_EQ(finite.open(), "");
  EXPECT_EQ(finite.clip_frames(), 12);
}

TEST(ClipTransport, TheLogReadsBackEveryDecisionExactly) {
  test::TempFolder dir("transport_log");
  const auto path = dir.path() / "log.jsonl";
  live::AllParams all;
  controllers::TransportLine line{17, false, -0.3, 0.25, 0.75, 33.30000000000001};
  {
    controllers::ControlLogWriter writer;
    ASSERT_EQ(writer.open(path), "");
    EXPECT_GT(writer.transport(4.0, line), 0);
    writer.close();
  }
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(path, all.params, events), "");
  ASSERT_EQ(events.size(), 1u);
  const controllers::ControlReplay replay(events);
  ASSERT_EQ(replay.transport_decisions().size(), 1u);
  const controllers::TransportLine& back = replay.transport_decisions()[0];
  EXPECT_EQ(back.frame, 17);
  EXPECT_FALSE(back.playing);
  EXPECT_EQ(back.speed, -0.3);
  EXPECT_EQ(back.loop_in, 0.25);
  EXPECT_EQ(back.loop_out, 0.75);
  EXPECT_EQ(back.position, line.position);
  // A speed beyond the transport's range is refused with the line named.
  std::vector<controllers::LoggedEvent> refused;
  const std::string error = controllers::parse_control_log(
      R"({"t": 1.0, "source": "transport", "frame": 3, "playing": true, "speed": 5, "loop_in": 0, "loop_out": 1, "position": 0})",
      "hand.jsonl", all.params, refused);
  EXPECT_EQ(error, "hand.jsonl:1: \"speed\" out of range");
}

// The controls reach the transport by OSC and the bindings: parameters
// (/cubism/transport/<param>) and the actions (/cubism/play, /cubism/jump N,
// a MIDI note bound to `action = "cue_point"`).
TEST(TransportControls, OscAndBoundNotesDriveTheTransport) {
  live::AllParams all;
  live::TransportParamIds ids;
  ids.playing = *all.params.find("transport.playing");
  ids.speed = *all.params.find("transport.speed");
  ids.loop_in = *all.params.find("transport.loop_in");
  ids.loop_out = *all.params.find("transport.loop_out");
  ids.scrub = *all.params.find("transport.scrub");
  app::Controls controls(all.params);
  controllers::Bindings bindings;
  ASSERT_EQ(controllers::parse_bindings("[[binding]]\nmidi = \"note\"\nnumber = 40\naction = \"cue_point\"\ntarget = \"4\"\n",
                                        "b.toml", bindings),
            "");
  ASSERT_EQ(controls.router().set_bindings(bindings), "");
  controllers::Bindings refused;
  EXPECT_EQ(controllers::parse_bindings("[[binding]]\nmidi = \"note\"\nnumber = 40\naction = \"jump\"\ntarget = \"9\"\n",
                                        "b.toml", refused),
            "b.toml:5:10: target: a cue point is 0 .. 7");
  capture::ClipTransport transport;
  controls.attach_transport(transport, ids);
  auto osc = [&](const char* address, double value, bool with_value = true) {
    controllers::DeviceEvent e;
    e.kind = controllers::DeviceKind::osc;
    e.address.assign(address);
    if (with_value) {
      e.arguments[0].type = 'f';
      e.arguments[0].number = value;
      e.argument_count = 1;
    }
    controls.inbox().push(e);
  };
  auto note = [&](int number) {
    controllers::DeviceEvent e;
    e.kind = controllers::DeviceKind::midi;
    e.device.assign("cubism");
    e.bytes[0] = 0x90;
    e.bytes[1] = static_cast<std::uint8_t>(number);
    e.bytes[2] = 100;
    e.byte_count = 3;
    controls.inbox().push(e);
  };
  std::int64_t n = 0;
  auto frame = [&] {
    controls.before_slice(static_cast<double>(n), n * 40'000'000);
    return transport.play(n++, kClipFrames);
  };
  EXPECT_EQ(frame().position, 0.0);
  osc("/cubism/transport/speed/raw", -1.0);
  EXPECT_EQ(frame().speed, -1.0);  // frame 1 plays at position 1, and steps back
  osc("/cubism/pause", 0, false);
  const capture::TransportState paused = frame();
  EXPECT_FALSE(paused.playing);
  EXPECT_EQ(paused.position, 0.0);
  osc("/cubism/transport/scrub", 0.25);  // of frames 0 .. 99
  EXPECT_EQ(frame().position, 24.75);
  note(40);  // cue point 4 at 24.75
  frame();
  osc("/cubism/play", 0, false);
  osc("/cubism/transport/speed/raw", 2.0);
  EXPECT_TRUE(frame().playing);
  EXPECT_EQ(frame().position, 26.75);
  osc("/cubism/jump", 4.0);
  EXPECT_EQ(frame().position, 24.75);
  osc("/cubism/restart", 0, false);
  EXPECT_EQ(frame().position, 0.0);
  osc("/cubism/jump", 11.0);  // no cue point: counted bad, no jump
  EXPECT_EQ(frame().position, 2.0);
  EXPECT_EQ(controls.router().counters().bad, 1u);
}

const std::vector<std::string> kIdentity = {
    "mosaic.grid_x=1",       "mosaic.grid_y=1",      "mosaic.scale=1",      "mosaic.scale.var=0",
    "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0",
    "mosaic.time_offset.var=0", "mosaic.texture=none"};

// The clip frame cube frame n plays by the logged decisions (as the transport steps them).
std::vector<std::int64_t> played_by(const std::vector<controllers::TransportLine>& lines, std::int64_t frames) {
  std::vector<capture::TransportDecision> decisions;
  for (const auto& l : lines) decisions.push_back({l.frame, {l.playing, l.speed, l.loop_in, l.loop_out, l.position}});
  capture::ClipTransport transport;
  transport.follow(decisions);
  std::vector<std::int64_t> played;
  for (std::int64_t n = 0; n < frames; ++n) played.push_back(capture::shown_frame(transport.play(n, kClipFrames), kClipFrames));
  return played;
}

TEST(TransportShow, ALiveRunDrivenWhileItPlaysIsReplayedFrameForFrameFromItsLog) {
  test::TempFolder dir("transport_show");
  const auto log = dir.path() / "controls.jsonl";
  const auto recording = dir.path() / "input.mkv";
  app::SessionOptions live;
  live.input = index_clip();
  live.transport = true;
  live.sets = kIdentity;
  live.lookahead = 3;
  live.past = 10;
  live.window = false;
  live.frames = 110;
  live.osc_port = -1;
  live.presets_folder = "/nonexistent";
  live.record_controls = log.string();
  live.record_input = recording.string();
  app::Controls* controls = nullptr;
  std::vector<capture::PixelBuffer> presented;
  std::vector<double> times;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.push_back(r.target->read_back());
        times.push_back(r.t);
        // The performer, at presented frames: reverse, half speed, double
        // speed, loop points, a cue set and jumped to, pause, play, restart.
        auto set = [&](const char* name, double value) { controls->change(*controls->params().find(name), value); };
        switch (r.k) {
          case 12: set("transport.speed", -1.0); break;
          case 24: set("transport.speed", 0.5); break;
          case 36: set("transport.speed", 2.0); break;
          case 46: set("transport.loop_in", 0.3), set("transport.loop_out", 0.45); break;
          case 58: controls->act(controllers::ActionKind::cue_point, 2.0); break;
          case 64: set("transport.speed", 1.0); break;
          case 72: controls->act(controllers::ActionKind::jump, 2.0); break;
          case 80: controls->act(controllers::ActionKind::pause); break;
          case 88: controls->act(controllers::ActionKind::play); break;
          case 94: controls->act(controllers::ActionKind::restart); break;
          case 100: set("transport.scrub", 0.9); break;
          default: break;
        }
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 110u);
  std::printf("live run under transport: %lld frames in, %lld dropped, %lld stood in\n",
              static_cast<long long>(result.stats.frames_in), static_cast<long long>(result.stats.dropped),
              static_cast<long long>(result.stats.stood_in));

  live::AllParams all;
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(log, all.params, events), "");
  const controllers::ControlReplay logged(events);
  const auto& decisions = logged.transport_decisions();
  ASSERT_GE(decisions.size(), 10u) << "frame 0 and one decision a change (the cue point changes nothing)";
  EXPECT_EQ(decisions.front().frame, 0);
  for (std::size_t i = 1; i < decisions.size(); ++i) EXPECT_GT(decisions[i].frame, decisions[i - 1].frame);

  // Replayed from the clip: the transport follows the log.
  auto replay = [&](const std::string& input, std::vector<capture::PixelBuffer>& out, std::vector<double>& out_times) {
    app::SessionOptions o;
    o.input = input;
    o.sets = kIdentity;
    o.lookahead = 3;
    o.past = 10;
    o.controls_file = log.string();
    o.presets_folder = "/nonexistent";
    const app::SessionResult r = app::run_render(o, [&](app::FrameReport& f) {
      out.push_back(f.target->read_back());
      out_times.push_back(f.t);
    });
    EXPECT_EQ(r.exit_code, 0) << r.error;
  };
  auto compare = [&](const char* what, const std::vector<capture::PixelBuffer>& out, const std::vector<double>& out_times) {
    ASSERT_EQ(out.size(), presented.size()) << what;
    int equal = 0;
    for (std::size_t k = 0; k < out.size(); ++k) {
      EXPECT_EQ(out_times[k], times[k]) << what << ": frame " << k;
      const bool same = std::isinf(test::psnr(out[k], presented[k]));
      EXPECT_TRUE(same) << what << ": frame " << k << " at t " << times[k];
      equal += same;
    }
    std::printf("%s: %d of %zu frames equal to the show\n", what, equal, out.size());
  };
  {
    // From the input recording: the frames in the order played, the gaps stood in for.
    std::vector<capture::PixelBuffer> out;
    std::vector<double> out_times;
    replay(recording.string(), out, out_times);
    compare("the recording's replay", out, out_times);
  }
  {
    // From the clip itself: the frames live stood in for (stand_in lines) stood in again.
    std::vector<capture::PixelBuffer> out;
    std::vector<double> out_times;
    replay(index_clip(), out, out_times);
    compare("the clip's replay", out, out_times);
  }

  // The same decisions at whole times (the log with its frame lines blanked, 90
  // frames): output frame k shows cube frame k, the clip frame the decisions play there.
  // The live run's stand-ins are blanked too: they say which frames a loaded
  // machine dropped there, not what the transport decided.
  std::ifstream in(log);
  std::ostringstream stripped;
  for (std::string line; std::getline(in, line);)
    stripped << (line.find("\"source\": \"frame\"") == std::string::npos &&
                         line.find("\"source\": \"stand_in\"") == std::string::npos
                     ? line
                     : "")
             << '\n';  // the line numbers kept
  const auto whole = dir.path() / "whole.jsonl";
  std::ofstream(whole) << stripped.str();
  const std::vector<std::int64_t> played = played_by(decisions, 90);
  app::SessionOptions o;
  o.input = index_clip();
  o.sets = kIdentity;
  o.lookahead = 3;
  o.past = 10;
  o.frames = 90;
  o.controls_file = whole.string();
  o.presets_folder = "/nonexistent";
  std::vector<std::int64_t> read;
  const app::SessionResult r = app::run_render(o, [&](app::FrameReport& f) {
    EXPECT_EQ(f.t, static_cast<double>(f.k));
    const capture::IndexReading reading = test::read_index(f.target->read_back());
    EXPECT_TRUE(reading.ok) << f.k;
    read.push_back(reading.rounded);
  });
  ASSERT_EQ(r.exit_code, 0) << r.error;
  EXPECT_EQ(read, played);
  // What the decisions played shows each control: reverse runs, repeats, skips.
  bool reversed = false, repeated = false, skipped = false;
  for (std::size_t n = 1; n < played.size(); ++n) {
    reversed |= played[n] == played[n - 1] - 1;
    repeated |= played[n] == played[n - 1];
    skipped |= played[n] == played[n - 1] + 2;
  }
  EXPECT_TRUE(reversed && repeated && skipped);
}

TEST(TransportShow, ARenderOfALogWithTransportLinesAndNoEndIsOneLineAskingForFrames) {
  test::TempFolder dir("transport_endless");
  const auto log = dir.path() / "controls.jsonl";
  std::ofstream(log) << R"({"t": 0.0, "source": "transport", "frame": 0, "playing": true, "speed": -1.0, "loop_in": 0.0, "loop_out": 1.0, "position": 50.0})"
                     << '\n';
  app::SessionOptions o;
  o.input = index_clip();
  o.controls_file = log.string();
  o.presets_folder = "/nonexistent";
  const app::SessionResult r = app::run_render(o);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.error.find("give --frames"), std::string::npos) << r.error;
  // With --frames it plays the clip backwards from frame 50.
  o.sets = kIdentity;
  o.frames = 5;
  std::vector<std::int64_t> read;
  const app::SessionResult played = app::run_render(o, [&](app::FrameReport& f) {
    read.push_back(test::read_index(f.target->read_back()).rounded);
  });
  ASSERT_EQ(played.exit_code, 0) << played.error;
  EXPECT_EQ(read, (std::vector<std::int64_t>{50, 49, 48, 47, 46}));
}

// The bank's and the stand-ins' lines: an input's number on a transport line
// (none: input 0, as every log before banks had transports), and runs of
// stood-in frames, read back by input.
TEST(ClipTransport, TransportAndStandInLinesNameTheirInput) {
  test::TempFolder dir("transport_bank_log");
  const auto path = dir.path() / "log.jsonl";
  {
    controllers::ControlLogWriter writer;
    ASSERT_EQ(writer.open(path), "");
    writer.transport(1.0, {0, true, 1.0, 0.0, 1.0, 0.0, 0});
    writer.transport(1.0, {0, true, -1.0, 0.0, 1.0, 5.0, 1});
    writer.stand_in(2.0, 0, 40, 3);
    writer.stand_in(2.0, 1, 12, 1);
    writer.close();
  }
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first.find("\"input\""), std::string::npos) << "input 0's line reads as before: " << first;
  live::AllParams all;
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(path, all.params, events), "");
  const controllers::ControlReplay replay(events);
  ASSERT_EQ(replay.transport_decisions_of(0).size(), 1u);
  ASSERT_EQ(replay.transport_decisions_of(1).size(), 1u);
  EXPECT_EQ(replay.transport_decisions_of(1)[0].speed, -1.0);
  EXPECT_EQ(replay.transport_decisions_of(1)[0].position, 5.0);
  EXPECT_EQ(replay.stand_ins_of(0), (std::vector<std::int64_t>{40, 41, 42}));
  EXPECT_EQ(replay.stand_ins_of(1), (std::vector<std::int64_t>{12}));
  EXPECT_TRUE(replay.stand_ins_of(2).empty());
  std::vector<controllers::LoggedEvent> refused;
  EXPECT_EQ(controllers::parse_control_log(R"({"t": 1.0, "source": "stand_in", "frame": 3, "count": 0})", "hand.jsonl",
                                           all.params, refused),
            "hand.jsonl:1: missing \"count\" (the frames stood in for, 1 or more)");
}

// A deck's [transport] and a scene's own keys over it.
TEST(ClipTransport, ADecksTransportKeysAndAScenesOwnOverThem) {
  const std::string recordings = test::recordings_folder().string();
  const std::string text = "[transport]\ntransport = true\nspeed = 0.5\nloop_in = 10\nloop_out = 60\ncues = [20, 30]\n"
                           "[[scene]]\ninput = \"" + recordings + "/index-320x240.mp4\"\nstyle = \"mosaic\"\n"
                           "[[scene]]\ninput = \"" + recordings + "/ball-320x240.mp4\"\nstyle = \"mosaic\"\n"
                           "speed = -1.0\nplaying = false\ntransport = false\n";
  app::Deck deck;
  ASSERT_EQ(app::parse_deck(text, "deck.toml", recordings, "/nonexistent", deck), "");
  ASSERT_EQ(deck.scenes.size(), 2u);
  const app::DeckTransport &a = deck.scenes[0].transport, &b = deck.scenes[1].transport;
  EXPECT_EQ(a.enabled, true);
  EXPECT_EQ(a.speed, 0.5);
  EXPECT_EQ(a.loop_in, 10.0);
  EXPECT_EQ(a.loop_out, 60.0);
  EXPECT_EQ(a.cues, (std::vector<double>{20.0, 30.0}));
  EXPECT_EQ(b.enabled, false);
  EXPECT_EQ(b.speed, -1.0);
  EXPECT_EQ(b.playing, false);
  EXPECT_EQ(b.loop_in, 10.0) << "the deck's, under the scene's own";
  app::Deck bad;
  EXPECT_EQ(app::parse_deck("[transport]\nspeed = 3\n[[scene]]\ninput = \"" + recordings +
                                "/index-320x240.mp4\"\nstyle = \"mosaic\"\n",
                            "deck.toml", recordings, "/nonexistent", bad),
            "deck.toml:2:9: transport.speed: 3 is outside -2 .. 2");
}

// The clip frames a logged transport plays at cube frames 0 .. frames - 1,
// the frames live stood in for showing the frame before.
std::vector<std::int64_t> played_with_stand_ins(const std::vector<controllers::TransportLine>& lines,
                                                const std::vector<std::int64_t>& stood_in, std::int64_t frames) {
  std::vector<std::int64_t> played = played_by(lines, frames);
  for (std::int64_t n : stood_in)
    if (n > 0 && n < frames) played[static_cast<std::size_t>(n)] = played[static_cast<std::size_t>(n - 1)];
  return played;
}

struct BankFrame {
  int input = 0;
  double t = 0.0;
  capture::PixelBuffer picture;
};

// `live --input A --input B --transport`: both files through their own
// transports; the performer switches to input 1, plays it in reverse and at
// half speed, switches back and doubles input 0's speed. Each decision is
// logged with its input, only the shown input's transport moved; the
// pictures read back show the clip frames the decisions play, live, in the
// render of the log (input 0's frames equal to the show's) and in a render
// at whole times (every frame exactly).
TEST(TransportShow, ABanksFileInputsEachPlayThroughTheirOwnTransportAndTheControlsActOnTheShownOne) {
  test::TempFolder dir("transport_bank");
  const auto log = dir.path() / "controls.jsonl";
  const auto copy = dir.path() / "index-copy.mp4";
  std::filesystem::copy_file(index_clip(), copy);
  app::SessionOptions live;
  live.input = index_clip();
  live.more_inputs = {copy.string()};
  live.transport = true;
  live.sets = kIdentity;
  live.lookahead = 3;
  live.past = 10;
  live.fps = 25.0;
  live.window = false;
  live.frames = 150;
  live.osc_port = -1;
  live.midi = false;
  live.panel = false;
  live.presets_folder = "/nonexistent";
  live.record_controls = log.string();
  app::Controls* controls = nullptr;
  std::vector<BankFrame> shown;
  // The performer's steps, each some frames after the switch before it showed (a loaded machine may hold one).
  int step = 0;
  std::int64_t since = 0;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        shown.push_back({r.input, r.t, r.target->read_back()});
        auto set = [&](const char* name, double value) { controls->change(*controls->params().find(name), value); };
        const std::int64_t after = r.k - since;
        if (step == 0 && r.k == 10) controls->act(controllers::ActionKind::input, -1.0, "1"), ++step;
        else if (step == 1 && r.input == 1) since = r.k, ++step;
        else if (step == 2 && after == 8) set("transport.speed", -1.0), ++step;
        else if (step == 3 && after == 24) set("transport.speed", 0.5), ++step;
        else if (step == 4 && after == 40) controls->act(controllers::ActionKind::input, -1.0, "0"), ++step;
        else if (step == 5 && r.input == 0) since = r.k, ++step;
        else if (step == 6 && after == 8) set("transport.speed", 2.0), ++step;
        else if (step == 7 && after == 20) controls->act(controllers::ActionKind::restart), ++step;
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(shown.size(), 150u);
  ASSERT_EQ(step, 8) << "the performer's steps did not all come within the run";
  EXPECT_EQ(result.stats.input_switches, 2);

  live::AllParams all;
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(log, all.params, events), "");
  const controllers::ControlReplay logged(events);
  const auto zero = logged.transport_decisions_of(0), one = logged.transport_decisions_of(1);
  ASSERT_FALSE(zero.empty());
  ASSERT_FALSE(one.empty());
  EXPECT_EQ(zero.front().frame, 0);
  EXPECT_EQ(one.front().frame, 0);
  auto speeds = [](const std::vector<controllers::TransportLine>& lines) {
    std::vector<double> out;
    for (const auto& l : lines)
      if (out.empty() || out.back() != l.speed) out.push_back(l.speed);
    return out;
  };
  // The speed acted on the shown input's transport alone.
  EXPECT_EQ(speeds(one), (std::vector<double>{1.0, -1.0, 0.5}));
  EXPECT_EQ(speeds(zero), (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(zero.back().position, 0.0) << "the restart, on input 0 shown again";

  const std::int64_t cube_frames = 400;
  const std::vector<std::vector<std::int64_t>> expected = {
      played_with_stand_ins(zero, logged.stand_ins_of(0), cube_frames),
      played_with_stand_ins(one, logged.stand_ins_of(1), cube_frames)};
  // Live: each picture shows a clip frame its input's decisions play near
  // its t (a t between two cube frames blends them, past reading where
  // their clip frames differ: left out; how many depends on the machine's load).
  int live_read = 0, unreadable = 0;
  std::vector<bool> readable;
  for (const BankFrame& f : shown) {
    const capture::IndexReading reading = test::read_index(f.picture);
    readable.push_back(reading.ok);
    if (!reading.ok) {
      ++unreadable;
      continue;
    }
    const auto& e = expected[static_cast<std::size_t>(f.input)];
    const auto lo = static_cast<std::size_t>(std::max(0.0, std::floor(f.t))), hi = static_cast<std::size_t>(std::ceil(f.t));
    ASSERT_LT(hi, e.size());
    EXPECT_TRUE(reading.rounded == e[lo] || reading.rounded == e[hi])
        << "input " << f.input << " at t " << f.t << " shows " << reading.rounded << ", its transport plays " << e[lo];
    live_read += reading.rounded == e[lo] || reading.rounded == e[hi];
  }

  // Render of the log: the same inputs at the same frames, input 0's pictures the show's.
  app::SessionOptions o;
  o.input = index_clip();
  o.more_inputs = {copy.string()};
  o.sets = kIdentity;
  o.lookahead = 3;
  o.past = 10;
  o.fps = 25.0;
  o.controls_file = log.string();
  o.presets_folder = "/nonexistent";
  o.progress = false;
  std::vector<BankFrame> rendered;
  const app::SessionResult r = app::run_render(o, [&](app::FrameReport& f) {
    rendered.push_back({f.input, f.t, f.target->read_back()});
  });
  ASSERT_EQ(r.exit_code, 0) << r.error;
  ASSERT_EQ(rendered.size(), shown.size());
  int equal = 0, of_input_0 = 0, other_input = 0;
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    // A switch replays at the first frame whose t reaches its line's stamp:
    // where live's t stood still over a few frames (a loaded machine) that
    // is a frame or two early (the bank's switch replay, not the transport's).
    other_input += rendered[k].input != shown[k].input;
    const capture::IndexReading reading = test::read_index(rendered[k].picture);
    const auto& e = expected[static_cast<std::size_t>(rendered[k].input)];
    const auto lo = static_cast<std::size_t>(std::floor(rendered[k].t)), hi = static_cast<std::size_t>(std::ceil(rendered[k].t));
    // (A frame live could not read lies between two clip frames its t blends: render shows it alike.)
    EXPECT_TRUE(!readable[k] || (reading.ok && (reading.rounded == e[lo] || reading.rounded == e[hi])))
        << "render frame " << k << " of input " << rendered[k].input << " at t " << rendered[k].t << " reads "
        << (reading.ok ? reading.rounded : -1) << ", its transport plays " << e[lo] << " (live: input " << shown[k].input
        << " at t " << shown[k].t << ")";
    if (rendered[k].input != 0 || shown[k].input != 0) continue;
    ++of_input_0;
    const bool same = std::isinf(test::psnr(rendered[k].picture, shown[k].picture));
    EXPECT_TRUE(same) << "frame " << k << " (input 0) at t " << shown[k].t;
    equal += same;
  }
  EXPECT_LE(other_input, 4) << "frames rendered showing another input than live";
  std::printf("bank under transport: %d live frames read as their transports play (%d unreadable); %d of %d frames "
              "of input 0 rendered equal to the show\n", live_read, unreadable, equal, of_input_0);

  // At whole times (the frame lines blanked): output frame k shows cube frame k of the input shown, exactly.
  std::ifstream in(log);
  std::ostringstream stripped;
  for (std::string line; std::getline(in, line);)
    stripped << (line.find("\"source\": \"frame\"") == std::string::npos ? line : "") << '\n';
  const auto whole = dir.path() / "whole.jsonl";
  std::ofstream(whole) << stripped.str();
  o.controls_file = whole.string();
  o.frames = 110;
  int read = 0;
  const app::SessionResult w = app::run_render(o, [&](app::FrameReport& f) {
    EXPECT_EQ(f.t, static_cast<double>(f.k));
    const capture::IndexReading reading = test::read_index(f.target->read_back());
    EXPECT_TRUE(reading.ok) << f.k;
    EXPECT_EQ(reading.rounded, expected[static_cast<std::size_t>(f.input)][static_cast<std::size_t>(f.k)])
        << "frame " << f.k << " of input " << f.input;
    ++read;
  });
  ASSERT_EQ(w.exit_code, 0) << w.error;
  EXPECT_EQ(read, 110);
}

// The analysis made to fall behind (CUBISM_TEST_SLOW_ANALYSIS_MS): live
// stands in for frames the capture queue dropped and logs them; render from
// the clip itself stands in the same frames, so it equals the show frame
// for frame, through the transport and without it.
class StandInReplay : public ::testing::TestWithParam<bool> {};

TEST_P(StandInReplay, AReplayFromTheClipStandsInTheFramesLiveStoodIn) {
  const bool transport = GetParam();
  test::TempFolder dir(transport ? "stand_in_transport" : "stand_in_plain");
  const auto log = dir.path() / "controls.jsonl";
  app::SessionOptions live;
  live.input = index_clip();
  live.transport = transport;
  live.sets = kIdentity;
  live.lookahead = 3;
  live.past = 10;
  live.window = false;
  live.frames = 90;
  live.osc_port = -1;
  live.presets_folder = "/nonexistent";
  live.record_controls = log.string();
  app::Controls* controls = nullptr;
  std::vector<capture::PixelBuffer> presented;
  ::setenv("CUBISM_TEST_SLOW_ANALYSIS_MS", "70", 1);
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.push_back(r.target->read_back());
        if (transport && r.k == 30) controls->change(*controls->params().find("transport.speed"), -1.0);
      },
      [&](app::Controls& c) { controls = &c; });
  ::unsetenv("CUBISM_TEST_SLOW_ANALYSIS_MS");
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 90u);
  live::AllParams all;
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(log, all.params, events), "");
  const controllers::ControlReplay logged(events);
  const std::vector<std::int64_t> stood_in = logged.stand_ins_of(0);
  ASSERT_GT(result.stats.stood_in, 0) << "the slowed analysis stood in for no frame";
  EXPECT_EQ(static_cast<std::int64_t>(stood_in.size()), result.stats.stood_in) << "every stand-in logged";

  app::SessionOptions o;
  o.input = index_clip();
  o.sets = kIdentity;
  o.lookahead = 3;
  o.past = 10;
  o.controls_file = log.string();
  o.presets_folder = "/nonexistent";
  o.progress = false;
  std::vector<capture::PixelBuffer> out;
  const app::SessionResult r = app::run_render(o, [&](app::FrameReport& f) { out.push_back(f.target->read_back()); });
  ASSERT_EQ(r.exit_code, 0) << r.error;
  ASSERT_EQ(out.size(), presented.size());
  // (Live may stand in past the last frame it showed, which render does not ingest.)
  EXPECT_GT(r.stats.stood_in, 0);
  EXPECT_LE(r.stats.stood_in, result.stats.stood_in);
  int equal = 0;
  for (std::size_t k = 0; k < out.size(); ++k) {
    const bool same = std::isinf(test::psnr(out[k], presented[k]));
    EXPECT_TRUE(same) << "frame " << k;
    equal += same;
  }
  std::printf("%s: live stood in for %lld frames; %d of %zu frames of the clip's replay equal to the show\n",
              transport ? "transport" : "plain file", static_cast<long long>(result.stats.stood_in), equal, out.size());
}

INSTANTIATE_TEST_SUITE_P(Input, StandInReplay, ::testing::Values(true, false),
                         [](const ::testing::TestParamInfo<bool>& info) { return info.param ? "transport" : "plain_file"; });

// A deck's [transport]: each file starts as its keys say (input 0 within
// clip frames 10 .. 29, input 1 in reverse with cue point 0 at clip frame
// 50, jumped to once it is shown), and `render --deck --controls` at whole
// times shows exactly the clip frames each input's logged decisions play.
TEST(TransportShow, ADecksTransportStartsEachFileAsItsKeysSayAndRenderReplaysThem) {
  test::TempFolder dir("transport_deck");
  const auto log = dir.path() / "controls.jsonl";
  const auto copy = dir.path() / "index-copy.mp4";
  std::filesystem::copy_file(index_clip(), copy);
  std::string identity;
  for (const std::string& set : kIdentity) identity += (identity.empty() ? "\"" : ", \"") + set + "\"";
  const auto deck = dir.path() / "deck.toml";
  std::ofstream(deck) << "[transport]\ntransport = true\nloop_in = 10\nloop_out = 29\n"
                      << "[[scene]]\nname = \"a\"\ninput = \"" << index_clip() << "\"\nstyle = \"mosaic\"\nset = ["
                      << identity << "]\n"
                      << "[[scene]]\nname = \"b\"\ninput = \"" << copy.string() << "\"\nstyle = \"mosaic\"\nset = ["
                      << identity << "]\nloop_in = 0\nloop_out = 99\nspeed = -1.0\ncues = [50]\n";
  app::SessionOptions live;
  live.deck_file = deck.string();
  live.lookahead = 3;
  live.past = 10;
  live.fps = 25.0;
  live.window = false;
  live.frames = 90;
  live.osc_port = -1;
  live.midi = false;
  live.panel = false;
  live.presets_folder = "/nonexistent";
  live.record_controls = log.string();
  app::Controls* controls = nullptr;
  int shown_b = 0;  // frames input b showed
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        if (r.k == 10) controls->act(controllers::ActionKind::input, -1.0, "b");
        if (r.input == 1 && shown_b++ == 5) controls->act(controllers::ActionKind::jump, 0.0);
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_GT(shown_b, 5) << "input b showed too late for the jump";
  live::AllParams all;
  std::vector<controllers::LoggedEvent> events;
  ASSERT_EQ(controllers::read_control_log(log, all.params, events), "");
  const controllers::ControlReplay logged(events);
  const auto zero = logged.transport_decisions_of(0), one = logged.transport_decisions_of(1);
  ASSERT_FALSE(zero.empty());
  ASSERT_GE(one.size(), 2u) << "frame 0 and the jump";
  EXPECT_EQ(zero.size(), 1u) << "input 0's transport was never acted on";
  const capture::LoopRange loop = capture::loop_range({true, 1.0, zero[0].loop_in, zero[0].loop_out, 0.0}, kClipFrames);
  EXPECT_EQ(loop.first, 10);
  EXPECT_EQ(loop.last, 29);
  EXPECT_EQ(zero[0].position, 10.0);
  EXPECT_EQ(one[0].speed, -1.0);
  EXPECT_EQ(one[0].position, 99.0) << "in reverse: from the loop's out point";
  EXPECT_EQ(one[1].position, 50.0) << "the deck's cue point 0";

  app::SessionOptions o;
  o.deck_file = deck.string();
  o.lookahead = 3;
  o.past = 10;
  o.fps = 25.0;
  o.frames = 60;
  o.presets_folder = "/nonexistent";
  o.progress = false;
  std::ifstream in(log);
  std::ostringstream stripped;
  for (std::string line; std::getline(in, line);)
    stripped << (line.find("\"source\": \"frame\"") == std::string::npos ? line : "") << '\n';
  const auto whole = dir.path() / "whole.jsonl";
  std::ofstream(whole) << stripped.str();
  o.controls_file = whole.string();
  const std::vector<std::vector<std::int64_t>> expected = {
      played_with_stand_ins(zero, logged.stand_ins_of(0), 60), played_with_stand_ins(one, logged.stand_ins_of(1), 60)};
  std::set<int> inputs;
  const app::SessionResult r = app::run_render(o, [&](app::FrameReport& f) {
    const capture::IndexReading reading = test::read_index(f.target->read_back());
    EXPECT_TRUE(reading.ok) << f.k;
    EXPECT_EQ(reading.rounded, expected[static_cast<std::size_t>(f.input)][static_cast<std::size_t>(f.k)])
        << "frame " << f.k << " of input " << f.input;
    inputs.insert(f.input);
  });
  ASSERT_EQ(r.exit_code, 0) << r.error;
  EXPECT_EQ(inputs, (std::set<int>{0, 1}));
}

}  // namespace
}  // namespace cubism

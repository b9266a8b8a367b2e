// Audio bound like controls: `audio = "low"` bindings (parse, errors, round
// trip), ControlRouter::hear's followers against the formula worked out
// here by brute force, the gate, triggers to actions and to parameter
// bursts, learn from sound, determinism, and the control log's
// "cause": "audio.low" written and read back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "audio/audio_features.hpp"
#include "controllers/audio_source.hpp"
#include "controllers/bindings.hpp"
#include "controllers/control_log.hpp"
#include "controllers/control_router.hpp"
#include "live/all_params.hpp"
#include "live/style.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

#include "count_allocations.hpp"

namespace cubism {
namespace {

using namespace controllers;

constexpr int kRate = 48000;
constexpr double kDt = 512.0 / kRate;  // one block

struct MosaicParams {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  MosaicParams() { style->declare(params); }
  live::ParamId id(const char* name) const { return *params.find(name); }
};

Bindings parse(const std::string& text) {
  Bindings b;
  EXPECT_EQ(parse_bindings(text, "test.toml", b), "");
  return b;
}

audio::AudioFeatures block(std::int64_t index) {
  audio::AudioFeatures f;
  f.block = index;
  f.sample_rate = kRate;
  f.end_sample = (index + 1) * 512;
  return f;
}

struct Frame {
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
};

Frame apply(ControlRouter& router) {
  Frame f;
  router.apply(0, f.applied, f.actions);
  return f;
}

// The follower as the header states it, written out again: the test's own arithmetic.
struct Follower {
  double attack, release, smoothing, gate;
  double e = 0.0, s = 0.0;
  double step(double v) {
    const double gated = v < gate ? 0.0 : v;
    const double tau = gated > e ? attack : release;
    const double k = tau > 0.0 ? 1.0 - std::exp(-kDt / tau) : 1.0;
    e = e + (gated - e) * k;
    if (e < 1e-6) e = 0.0;
    s = smoothing > 0.0 ? s + (e - s) * (1.0 - std::exp(-kDt / smoothing)) : e;
    if (s < 1e-6) s = 0.0;
    return s;
  }
};

// mosaic.rotation is linear over -180 .. 180 degrees.
double rotation_at(double unit) { return -180.0 + 360.0 * unit; }

// ---- the bindings file

TEST(AudioBindings, ParseEveryKeyAndRoundTrip) {
  const Bindings b = parse(R"([[binding]]
audio = "low"
param = "mosaic.zoom"
range = [0.2, 0.9]
invert = true
curve = "exponential"
attack = 0.02
release = 0.5
smoothing = 0.1
gate = 0.15

[[binding]]
audio = "beat"
action = "style"

[[binding]]
audio = "onset"
action = "input"
target = 2

[[binding]]
audio = "onset"
param = "mosaic.rotation"
release = 0.1

[[binding]]
audio = "bpm"
param = "mosaic.scale"
)");
  ASSERT_EQ(b.list.size(), 5u);
  const Binding& low = b.list[0];
  ASSERT_TRUE(low.audio.has_value());
  EXPECT_EQ(*low.audio, AudioSource::low);
  EXPECT_EQ(low.param, "mosaic.zoom");
  EXPECT_EQ(low.range_low, 0.2);
  EXPECT_EQ(low.range_high, 0.9);
  EXPECT_TRUE(low.invert);
  EXPECT_EQ(low.curve, ControlCurve::exponential);
  EXPECT_EQ(low.attack, 0.02);
  EXPECT_EQ(low.release, 0.5);
  EXPECT_EQ(low.smoothing, 0.1);
  EXPECT_EQ(low.gate, 0.15);
  EXPECT_EQ(*b.list[1].audio, AudioSource::beat);
  EXPECT_EQ(b.list[1].action, ActionKind::style);
  EXPECT_EQ(b.list[2].action, ActionKind::input);
  EXPECT_EQ(b.list[2].target, "2");
  EXPECT_EQ(*b.list[3].audio, AudioSource::onset);
  EXPECT_EQ(b.list[3].release, 0.1);
  EXPECT_EQ(b.list[3].attack, 0.01) << "the defaults";
  EXPECT_EQ(*b.list[4].audio, AudioSource::bpm);
  EXPECT_EQ(b.list[4].release, 0.25);
  EXPECT_EQ(b.list[4].smoothing, 0.0);
  EXPECT_EQ(b.list[4].gate, 0.0);

  const std::string text = format_bindings(b);
  EXPECT_NE(text.find("audio = \"low\""), std::string::npos) << text;
  EXPECT_EQ(text.find("pickup"), std::string::npos) << "no pickup for audio:\n" << text;
  Bindings again;
  ASSERT_EQ(parse_bindings(text, "again.toml", again), "") << text;
  ASSERT_EQ(again.list.size(), b.list.size());
  for (std::size_t i = 0; i < b.list.size(); ++i) {
    const Binding &x = b.list[i], &y = again.list[i];
    EXPECT_EQ(x.audio, y.audio) << i;
    EXPECT_EQ(x.param, y.param) << i;
    EXPECT_EQ(x.action, y.action) << i;
    EXPECT_EQ(x.target, y.target) << i;
    EXPECT_EQ(x.range_low, y.range_low) << i;
    EXPECT_EQ(x.range_high, y.range_high) << i;
    EXPECT_EQ(x.invert, y.invert) << i;
    EXPECT_EQ(x.curve, y.curve) << i;
    EXPECT_EQ(x.attack, y.attack) << i;
    EXPECT_EQ(x.release, y.release) << i;
    EXPECT_EQ(x.smoothing, y.smoothing) << i;
    EXPECT_EQ(x.gate, y.gate) << i;
  }
  EXPECT_EQ(format_bindings(again), text) << "a fixed point";
}

TEST(AudioBindings, MalformedOnesNameLineAndColumnAndKeepTheLastGood) {
  const Bindings kept = parse("[[binding]]\naudio = \"mid\"\nparam = \"mosaic.zoom\"\n");
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"[[binding]]\naudio = \"bass\"\nparam = \"a.b\"\n", "test.toml:2:9: audio: expected level, low, mid, high, onset, beat or bpm"},
      {"[[binding]]\naudio = 3\nparam = \"a.b\"\n", "test.toml:2:9: audio: expected a string"},
      {"[[binding]]\naudio = \"low\"\nmidi = \"cc\"\nnumber = 1\nparam = \"a.b\"\n",
       "test.toml:1:1: a binding needs exactly one of `midi`, `hid` or `audio`"},
      {"[[binding]]\nparam = \"a.b\"\n", "test.toml:1:1: a binding needs exactly one of `midi`, `hid` or `audio`"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\nattack = -0.1\n", "test.toml:4:10: attack: must be 0 or more"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\nrelease = nan\n", "test.toml:4:11: release: expected a finite number"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\nsmoothing = inf\n", "test.toml:4:13: smoothing: expected a finite number"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\nsmoothing = \"slow\"\n", "test.toml:4:13: smoothing: expected a number"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\ngate = 1.5\n", "test.toml:4:8: gate: must be 0 .. 1"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\ngate = -0.5\n", "test.toml:4:8: gate: must be 0 .. 1"},
      {"[[binding]]\naudio = \"low\"\naction = \"style\"\n",
       "test.toml:3:10: action: audio.low is continuous: only a trigger (audio = \"onset\" or \"beat\") drives an action"},
      {"[[binding]]\naudio = \"bpm\"\naction = \"tap\"\n", "test.toml:3:10: action: audio.bpm is continuous"},
      {"[[binding]]\naudio = \"beat\"\naction = \"preset\"\n", "test.toml:3:10: action: a preset action needs `target`"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\npickup = false\n", "test.toml:4:10: pickup: is for a MIDI or HID binding"},
      {"[[binding]]\naudio = \"low\"\nparam = \"a.b\"\nfeedback = true\n", "test.toml:4:12: feedback: is for a MIDI cc"},
      {"[[binding]]\nmidi = \"cc\"\nnumber = 1\nparam = \"a.b\"\nattack = 0.1\n", "test.toml:5:10: attack: is for an `audio` binding"},
      {"[[binding]]\nhid = \"054c:05c4\"\nfield = \"left_x\"\nparam = \"a.b\"\ngate = 0.1\n", "test.toml:5:8: gate: is for an `audio` binding"},
  };
  for (const Case& c : cases) {
    Bindings out = kept;
    const std::string error = parse_bindings(c.text, "test.toml", out);
    EXPECT_EQ(error.rfind(c.expected, 0), 0u) << "got: " << error << "\nfor: " << c.text;
    EXPECT_EQ(error.find('\n'), std::string::npos) << "one line";
    ASSERT_EQ(out.list.size(), 1u) << "the last good bindings stay";
    EXPECT_EQ(*out.list[0].audio, AudioSource::mid);
  }
  // The edges are in: 0 seconds (no follower) and a gate of 1.
  Bindings edges;
  EXPECT_EQ(parse_bindings("[[binding]]\naudio = \"high\"\nparam = \"a.b\"\nattack = 0\nrelease = 0\ngate = 1\n",
                           "test.toml", edges),
            "");
}

TEST(AudioBindings, AMidiMessageNeverMovesAnAudioBinding) {
  Binding b = parse("[[binding]]\naudio = \"low\"\nparam = \"mosaic.zoom\"\n").list[0];
  MidiMessage m;
  m.type = MidiType::control_change;
  m.channel = 0;
  m.number = -1;  // what an audio binding's unused MIDI fields hold
  EXPECT_FALSE(b.matches(m, "cubism"));
  m.number = 0;
  EXPECT_FALSE(b.matches(m, "cubism"));
}

// ---- hear(): the followers

// One block a frame, a signal of steps, ramps and a held value through
// attack, release, smoothing and the binding's range: every frame's value is
// the formula's, and caused by audio.low.
TEST(AudioModulation, TheFollowerIsTheFormulaBlockForBlock) {
  MosaicParams m;
  ControlRouter router(m.params);
  ASSERT_EQ(router.set_bindings(parse("[[binding]]\naudio = \"low\"\nparam = \"mosaic.rotation\"\nrange = [0.1, 0.9]\n"
                                      "attack = 0.02\nrelease = 0.3\nsmoothing = 0.05\n")),
            "");
  Follower expected{0.02, 0.3, 0.05, 0.0};
  const live::ParamId rotation = m.id("mosaic.rotation");
  for (int i = 0; i < 1400; ++i) {
    audio::AudioFeatures f = block(i);
    // 0 for 20 blocks, 1 for 40, a ramp down over 100, 0.6 held, silence (long enough to decay to 0)
    f.low = i < 20 ? 0.0f : i < 60 ? 1.0f : i < 160 ? static_cast<float>(1.0 - (i - 60) / 100.0) : i < 250 ? 0.6f : 0.0f;
    f.mid = 0.9f;  // other bands move nothing
    f.level = 0.3f;
    router.hear(f);
    const Frame frame = apply(router);
    const double s = expected.step(f.low);
    const double want = rotation_at(0.1 + 0.8 * s);
    EXPECT_NEAR(m.params.value(rotation), want, 1e-9) << "block " << i;
    ASSERT_LE(frame.applied.size(), 1u);
    if (i == 0 || (i > 20 && i < 160)) {
      ASSERT_EQ(frame.applied.size(), 1u) << "block " << i << ": it moved";
    }
    if (!frame.applied.empty()) {
      EXPECT_EQ(frame.applied[0].cause, audio_cause(AudioSource::low));
    }
  }
  EXPECT_EQ(router.counters().audio_blocks, 1400u);
  EXPECT_EQ(expected.s, 0.0) << "the formula's decay ended";
  // A follower that fell to 0 stays there and sends nothing more.
  for (int i = 1400; i < 1410; ++i) {
    router.hear(block(i));
    EXPECT_TRUE(apply(router).applied.empty());
  }
  EXPECT_NEAR(m.params.value(rotation), rotation_at(0.1), 1e-9);
}

// Several blocks in one frame: each steps the follower; the last one's value is the frame's.
TEST(AudioModulation, BlocksOfOneFrameCoalesceToTheLast) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\naudio = \"high\"\nparam = \"mosaic.rotation\"\nattack = 0.05\n"));
  Follower expected{0.05, 0.25, 0.0, 0.0};
  for (int frame = 0; frame < 30; ++frame) {
    double s = 0.0;
    for (int k = 0; k < 3; ++k) {
      audio::AudioFeatures f = block(frame * 3 + k);
      f.high = static_cast<float>((frame * 3 + k) % 7) / 7.0f;
      router.hear(f);
      s = expected.step(f.high);
    }
    const Frame applied = apply(router);
    EXPECT_NEAR(m.params.value(m.id("mosaic.rotation")), rotation_at(s), 1e-9) << frame;
    EXPECT_LE(applied.applied.size(), 1u);
  }
  EXPECT_GT(router.counters().coalesced, 0u);
}

// A value below the gate counts as 0; at or above it passes whole.
TEST(AudioModulation, TheGateHoldsBackWhatLiesBelowIt) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\naudio = \"mid\"\nparam = \"mosaic.rotation\"\nattack = 0\nrelease = 0\n"
                            "gate = 0.4\n"));
  const live::ParamId rotation = m.id("mosaic.rotation");
  const float values[] = {0.1f, 0.39f, 0.4f, 0.7f, 0.2f, 0.45f};
  const double want[] = {0.0, 0.0, 0.4, 0.7, 0.0, 0.45};
  for (int i = 0; i < 6; ++i) {
    audio::AudioFeatures f = block(i);
    f.mid = values[i];
    router.hear(f);
    apply(router);
    EXPECT_NEAR(m.params.value(rotation), rotation_at(static_cast<double>(static_cast<float>(want[i]))), 1e-9) << i;
  }
  // With a follower, the gated signal still falls with the release.
  ControlRouter slow(m.params);
  slow.set_bindings(parse("[[binding]]\naudio = \"mid\"\nparam = \"mosaic.rotation\"\ngate = 0.4\n"));
  Follower expected{0.01, 0.25, 0.0, 0.4};
  for (int i = 0; i < 60; ++i) {
    audio::AudioFeatures f = block(i);
    f.mid = i < 30 ? 0.8f : 0.35f;
    slow.hear(f);
    apply(slow);
    EXPECT_NEAR(m.params.value(rotation), rotation_at(expected.step(f.mid)), 1e-9) << i;
  }
}

// A steady sound leaves the parameter to other hands: nothing is sent while the position holds.
TEST(AudioModulation, ASteadySoundLetsOtherHandsMoveTheParameter) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\naudio = \"level\"\nparam = \"mosaic.rotation\"\nattack = 0\nrelease = 0\n"));
  const live::ParamId rotation = m.id("mosaic.rotation");
  audio::AudioFeatures f = block(0);
  f.level = 0.5f;
  router.hear(f);
  apply(router);
  EXPECT_NEAR(m.params.value(rotation), 0.0, 1e-9);
  router.change(rotation, 90.0);
  apply(router);
  for (int i = 1; i < 5; ++i) {
    f.block = i;
    router.hear(f);
    EXPECT_TRUE(apply(router).applied.empty());
  }
  EXPECT_EQ(m.params.value(rotation), 90.0);
  f.level = 0.25f;
  router.hear(f);
  apply(router);
  EXPECT_NEAR(m.params.value(rotation), -90.0, 1e-9) << "0.25 of -180 .. 180: the sound moved again";
}

// ---- triggers

TEST(AudioModulation, ATriggerActsOncePerTriggerCausedByItsSource) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\naudio = \"beat\"\naction = \"style\"\n"
                            "[[binding]]\naudio = \"onset\"\naction = \"input\"\ntarget = \"b.2\"\n"));
  int beats = 0, onsets = 0, style_actions = 0, input_actions = 0;
  for (int frame = 0; frame < 100; ++frame) {
    for (int k = 0; k < 3; ++k) {
      const int i = frame * 3 + k;
      audio::AudioFeatures f = block(i);
      f.beat = i % 23 == 0 || i % 23 == 1;  // two in a row count twice: each is a trigger
      f.onset = i % 10 == 4;
      beats += f.beat;
      onsets += f.onset;
      router.hear(f);
    }
    const Frame out = apply(router);
    for (const Action& a : out.actions) {
      if (a.kind == ActionKind::style) {
        ++style_actions;
        EXPECT_EQ(a.cause, audio_cause(AudioSource::beat));
        EXPECT_TRUE(a.target.empty()) << "the next style";
      } else {
        ASSERT_EQ(a.kind, ActionKind::input);
        ++input_actions;
        EXPECT_EQ(a.cause, audio_cause(AudioSource::onset));
        EXPECT_EQ(a.target, "b.2");
      }
    }
    EXPECT_TRUE(out.applied.empty());
  }
  EXPECT_EQ(style_actions, beats);
  EXPECT_EQ(input_actions, onsets);
  EXPECT_EQ(beats, 27);
  EXPECT_EQ(onsets, 30);
}

// A trigger bound to a parameter: 1 on its block, then exp(-t / release) down to 0.
TEST(AudioModulation, ATriggerBoundToAParameterBurstsAndDecays) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\naudio = \"onset\"\nparam = \"mosaic.rotation\"\nrelease = 0.1\n"
                            "attack = 5\ngate = 0.9\n"));  // attack and gate leave a trigger alone
  const live::ParamId rotation = m.id("mosaic.rotation");
  double e = 0.0;
  int sent_after_silence = 0;
  for (int i = 0; i < 1000; ++i) {
    audio::AudioFeatures f = block(i);
    f.onset = i == 5 || i == 40;
    f.low = 1.0f;
    router.hear(f);
    const Frame out = apply(router);
    e = f.onset ? 1.0 : e * std::exp(-kDt / 0.1);
    if (e < 1e-6) e = 0.0;
    EXPECT_NEAR(m.params.value(rotation), rotation_at(e), 1e-9) << i;
    if (f.onset) {
      EXPECT_EQ(m.params.value(rotation), 180.0) << "the top at once";
    }
    if (i > 600) sent_after_silence += static_cast<int>(out.applied.size());
  }
  EXPECT_EQ(e, 0.0) << "the decay ended";
  EXPECT_EQ(sent_after_silence, 0);
  ControlRouter again(m.params);
  again.set_bindings(parse("[[binding]]\naudio = \"beat\"\nparam = \"mosaic.rotation\"\nrelease = 0\n"));
  audio::AudioFeatures f = block(0);
  f.beat = true;
  again.hear(f);
  apply(again);
  EXPECT_EQ(m.params.value(rotation), 180.0);
  f.beat = false;
  again.hear(f);
  apply(again);
  EXPECT_EQ(m.params.value(rotation), -180.0) << "release 0: the burst is one block long";
}

// ---- determinism

TEST(AudioModulation, TheSameBlocksGiveTheSameChanges) {
  const char* bindings = "[[binding]]\naudio = \"low\"\nparam = \"mosaic.zoom\"\ncurve = \"logarithmic\"\nsmoothing = 0.2\n"
                         "[[binding]]\naudio = \"high\"\nparam = \"mosaic.rotation\"\ninvert = true\ngate = 0.2\n"
                         "[[binding]]\naudio = \"bpm\"\nparam = \"mosaic.scale\"\n"
                         "[[binding]]\naudio = \"onset\"\nparam = \"mosaic.offset_x\"\n"
                         "[[binding]]\naudio = \"beat\"\naction = \"freeze\"\n";
  MosaicParams a, b;
  ControlRouter first(a.params), second(b.params);
  first.set_bindings(parse(bindings));
  second.set_bindings(parse(bindings));
  std::uint32_t seed = 12345;
  auto next = [&] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<float>(seed >> 8) / static_cast<float>(1u << 24);
  };
  std::size_t changes = 0, actions = 0;
  for (int frame = 0; frame < 300; ++frame) {
    for (int k = 0; k < 1 + frame % 4; ++k) {
      audio::AudioFeatures f = block(frame * 4 + k);
      f.low = next();
      f.high = next();
      f.tempo = next();
      f.onset = next() < 0.1f;
      f.beat = next() < 0.05f;
      first.hear(f);
      second.hear(f);
    }
    const Frame x = apply(first), y = apply(second);
    ASSERT_EQ(x.applied.size(), y.applied.size()) << frame;
    for (std::size_t i = 0; i < x.applied.size(); ++i) {
      EXPECT_EQ(x.applied[i].id, y.applied[i].id);
      EXPECT_EQ(x.applied[i].value, y.applied[i].value) << "bit for bit";
      EXPECT_EQ(x.applied[i].cause, y.applied[i].cause);
    }
    ASSERT_EQ(x.actions.size(), y.actions.size()) << frame;
    changes += x.applied.size();
    actions += x.actions.size();
  }
  EXPECT_GT(changes, 800u);
  EXPECT_GT(actions, 10u);
}

// hear() and the frame's apply() allocate nothing once warm, however the bindings move.
TEST(AudioModulation, HearingAllocatesNothing) {
#ifdef CUBISM_COUNTS_ALLOCATIONS
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\naudio = \"low\"\nparam = \"mosaic.zoom\"\nsmoothing = 0.1\n"
                            "[[binding]]\naudio = \"onset\"\nparam = \"mosaic.rotation\"\n"
                            "[[binding]]\naudio = \"beat\"\naction = \"preset\"\ntarget = \"calm\"\n"));
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  applied.reserve(16);
  actions.reserve(64);
  std::uint64_t blocks = 0, changes = 0, acted = 0;
  for (int frame = 0; frame < 400; ++frame) {
    if (frame == 10) counting_allocations = true;  // warm: the router's own vectors have swapped in
    for (int k = 0; k < 3; ++k) {
      audio::AudioFeatures f = block(frame * 3 + k);
      f.low = static_cast<float>((frame * 3 + k) % 11) / 10.0f;
      f.onset = k == 1 && frame % 5 == 0;
      f.beat = k == 2 && frame % 7 == 0;
      router.hear(f);
      ++blocks;
    }
    router.apply(0, applied, actions);
    changes += applied.size();
    acted += actions.size();
  }
  counting_allocations = false;
  EXPECT_EQ(allocations, 0u) << "heap calls in " << blocks << " blocks";
  EXPECT_GT(changes, 700u);
  EXPECT_EQ(acted, 58u);  // frames 0, 7, ..., 399
  // The counter counts.
  counting_allocations = true;
  std::vector<int>* probe = new std::vector<int>(8);
  delete probe;
  counting_allocations = false;
  EXPECT_GE(allocations, 2u);
#else
  GTEST_SKIP() << "the sanitizers replace malloc themselves: the Release build (make test) counts the allocations";
#endif
}

// ---- learn from sound

struct Bands {
  float level, low, mid, high;
  float level_raw = -1, low_raw = -1, mid_raw = -1, high_raw = -1;  // -1: the normalised value / 10
};

audio::AudioFeatures with(std::int64_t i, const Bands& b) {
  audio::AudioFeatures f = block(i);
  f.level = b.level, f.low = b.low, f.mid = b.mid, f.high = b.high;
  f.level_raw = b.level_raw >= 0 ? b.level_raw : b.level / 10;
  f.low_raw = b.low_raw >= 0 ? b.low_raw : b.low / 10;
  f.mid_raw = b.mid_raw >= 0 ? b.mid_raw : b.mid / 10;
  f.high_raw = b.high_raw >= 0 ? b.high_raw : b.high / 10;
  return f;
}

// Feeds `quiet` then `loud` until learn binds (at most `most` loud blocks); returns the loud blocks it took, -1 if none bound.
int learn_with(ControlRouter& router, const Bands& quiet, const Bands& loud, int most = 20) {
  std::int64_t i = 0;
  for (int k = 0; k < 5; ++k) router.hear(with(i++, quiet));
  for (int k = 1; k <= most; ++k) {
    router.hear(with(i++, loud));
    if (!router.learning()) return k;
  }
  return -1;
}

TEST(AudioLearn, TheBandThatRisesIsBoundAfterThreeBlocks) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\naudio = \"high\"\nparam = \"mosaic.zoom\"\n"
                            "[[binding]]\naudio = \"mid\"\nparam = \"mosaic.rotation\"\n"));
  router.learn(m.id("mosaic.zoom"));
  // The bass comes in: low rises by 0.8; mid holds; high rises 0.15; level 0.5 (not every band: not level).
  EXPECT_EQ(learn_with(router, {0.2f, 0.1f, 0.3f, 0.2f}, {0.7f, 0.9f, 0.3f, 0.35f}), 3);
  Binding learned;
  ASSERT_TRUE(router.take_learned(learned));
  ASSERT_TRUE(learned.audio.has_value());
  EXPECT_EQ(*learned.audio, AudioSource::low);
  EXPECT_EQ(learned.param, "mosaic.zoom");
  EXPECT_FALSE(router.take_learned(learned)) << "handed over once";
  // It replaced the earlier audio binding of mosaic.zoom; mosaic.rotation's stays.
  int zoom_bindings = 0;
  for (const Binding& b : router.bindings().list)
    if (b.param == "mosaic.zoom") {
      ++zoom_bindings;
      EXPECT_EQ(*b.audio, AudioSource::low);
    }
  EXPECT_EQ(zoom_bindings, 1);
  EXPECT_EQ(router.bindings().list.size(), 2u);
  // And it drives at once.
  router.hear(with(100, {0.7f, 1.0f, 0.3f, 0.35f}));
  const Frame out = apply(router);
  bool zoom_moved = false;
  for (const AppliedChange& c : out.applied)
    if (c.id == m.id("mosaic.zoom")) {
      zoom_moved = true;
      EXPECT_EQ(c.cause, audio_cause(AudioSource::low));
    }
  EXPECT_TRUE(zoom_moved);
  std::string line;
  router.for_each_monitor_line([&](std::string_view l) { line = std::string(l); });
  EXPECT_EQ(line, "learn: audio.low -> mosaic.zoom");
}

TEST(AudioLearn, ARiseUnder0_4OrShorterThanThreeBlocksBindsNothing) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.learn(m.id("mosaic.zoom"));
  EXPECT_EQ(learn_with(router, {0.2f, 0.1f, 0.3f, 0.2f}, {0.3f, 0.49f, 0.3f, 0.2f}), -1) << "a rise of 0.39";
  // Two loud blocks, then quiet: no three in a row.
  ControlRouter brief(m.params);
  brief.learn(m.id("mosaic.zoom"));
  for (int round = 0; round < 5; ++round) {
    brief.hear(with(round * 3, {0.2f, 0.1f, 0.3f, 0.2f}));
    brief.hear(with(round * 3 + 1, {0.2f, 0.9f, 0.3f, 0.2f}));
    brief.hear(with(round * 3 + 2, {0.2f, 0.9f, 0.3f, 0.2f}));
  }
  EXPECT_TRUE(brief.learning());
  brief.hear(with(16, {0.2f, 0.9f, 0.3f, 0.2f}));
  EXPECT_FALSE(brief.learning()) << "the third in a row";
  // The lowest counts from the last learn() on, not from before it.
  ControlRouter late(m.params);
  late.learn(m.id("mosaic.zoom"));
  late.hear(with(0, {0.0f, 0.0f, 0.0f, 0.0f}));
  late.cancel_learn();
  late.learn(m.id("mosaic.zoom"));
  EXPECT_EQ(learn_with(late, {0.2f, 0.5f, 0.3f, 0.2f}, {0.2f, 0.8f, 0.3f, 0.2f}), -1);
}

TEST(AudioLearn, TheBiggestRiseWinsTiesGoByTheRawRiseAndABroadbandRiseIsLevel) {
  MosaicParams m;
  Binding learned;
  {
    ControlRouter router(m.params);
    router.learn(m.id("mosaic.zoom"));
    EXPECT_EQ(learn_with(router, {0.2f, 0.1f, 0.1f, 0.1f}, {0.6f, 0.6f, 0.95f, 0.2f}), 3);
    ASSERT_TRUE(router.take_learned(learned));
    EXPECT_EQ(*learned.audio, AudioSource::mid);
  }
  {
    // low and mid both wake to 1 through the automatic gain; the high hat's raw energy rose most.
    ControlRouter router(m.params);
    router.learn(m.id("mosaic.zoom"));
    Bands quiet{0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    Bands loud{0.5f, 0.2f, 1.0f, 0.97f, 0.3f, 0.01f, 0.02f, 0.25f};
    EXPECT_EQ(learn_with(router, quiet, loud), 3);
    ASSERT_TRUE(router.take_learned(learned));
    EXPECT_EQ(*learned.audio, AudioSource::high);
  }
  {
    ControlRouter router(m.params);
    router.learn(m.id("mosaic.zoom"));
    EXPECT_EQ(learn_with(router, {0.1f, 0.1f, 0.1f, 0.1f}, {0.9f, 0.8f, 0.7f, 0.6f}), 3);
    ASSERT_TRUE(router.take_learned(learned));
    EXPECT_EQ(*learned.audio, AudioSource::level) << "every band rose: the music got louder";
  }
  {
    ControlRouter router(m.params);
    router.learn(m.id("mosaic.zoom"));
    EXPECT_EQ(learn_with(router, {0.1f, 0.5f, 0.5f, 0.5f}, {0.8f, 0.7f, 0.7f, 0.7f}), 3);
    ASSERT_TRUE(router.take_learned(learned));
    EXPECT_EQ(*learned.audio, AudioSource::level) << "only level rose";
  }
}

// A value that is not finite (a broken block) is no lowest and no rise.
TEST(AudioLearn, ABlockThatIsNotFiniteIsPassedOver) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.learn(m.id("mosaic.zoom"));
  router.hear(with(0, {NAN, NAN, NAN, INFINITY, NAN, NAN, NAN, NAN}));
  router.hear(with(1, {-INFINITY, NAN, NAN, NAN}));
  EXPECT_EQ(learn_with(router, {0.2f, 0.1f, 0.3f, 0.2f}, {0.3f, 0.9f, 0.3f, 0.2f}), 3);
  Binding learned;
  ASSERT_TRUE(router.take_learned(learned));
  EXPECT_EQ(*learned.audio, AudioSource::low);
}

TEST(AudioLearn, MidiThatComesFirstWins) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.learn(m.id("mosaic.zoom"));
  router.hear(with(0, {0.1f, 0.1f, 0.1f, 0.1f}));
  router.hear(with(1, {0.1f, 0.9f, 0.1f, 0.1f}));
  DeviceEvent cc;
  cc.kind = DeviceKind::midi;
  cc.device.assign("cubism");
  cc.bytes = {0xB0, 20, 64};
  cc.byte_count = 3;
  router.handle(cc, 1, 0);
  EXPECT_FALSE(router.learning());
  for (int i = 2; i < 10; ++i) router.hear(with(i, {0.1f, 0.9f, 0.1f, 0.1f}));
  Binding learned;
  ASSERT_TRUE(router.take_learned(learned));
  EXPECT_FALSE(learned.audio.has_value());
  EXPECT_EQ(learned.number, 20);
  EXPECT_FALSE(router.take_learned(learned)) << "the sound bound nothing after";
  ASSERT_EQ(router.bindings().list.size(), 1u);
}

// ---- the control log

TEST(AudioControlLog, TheCauseIsWrittenAsTheSourceAndReadBack) {
  test::TempFolder dir("audio-log");
  MosaicParams m;
  const auto path = dir.path() / "controls.jsonl";
  ControlLogWriter writer;
  ASSERT_EQ(writer.open(path), "");
  const live::ParamSpec& zoom = m.params.spec(m.id("mosaic.zoom"));
  Action style;
  style.kind = ActionKind::style;
  style.cause = audio_cause(AudioSource::beat);
  EXPECT_EQ(writer.param(1.0, zoom, 1.5, audio_cause(AudioSource::low)), 1);
  EXPECT_EQ(writer.action(1.5, style), 2);
  EXPECT_EQ(writer.param(2.0, zoom, 2.0, audio_cause(AudioSource::bpm)), 3);
  EXPECT_EQ(writer.param(2.0, zoom, 2.5, -1), 4);
  writer.close();
  std::ifstream file(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(file, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], R"({"t": 1.0, "source": "param", "name": "mosaic.zoom", "value": 1.5, "cause": "audio.low"})");
  EXPECT_EQ(lines[1], R"({"t": 1.5, "source": "action", "action": "style", "cause": "audio.beat"})");
  EXPECT_EQ(lines[2], R"({"t": 2.0, "source": "param", "name": "mosaic.zoom", "value": 2.0, "cause": "audio.bpm"})");
  EXPECT_EQ(lines[3], R"({"t": 2.0, "source": "param", "name": "mosaic.zoom", "value": 2.5})");

  std::vector<LoggedEvent> events;
  ASSERT_EQ(read_control_log(path, m.params, events), "");
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0].cause, audio_cause(AudioSource::low));
  EXPECT_EQ(events[1].action.cause, audio_cause(AudioSource::beat));
  EXPECT_EQ(events[2].cause, audio_cause(AudioSource::bpm));
  EXPECT_EQ(events[3].cause, -1);

  ControlReplay replay(events);
  EXPECT_TRUE(replay.holds_audio(AudioSource::low, m.id("mosaic.zoom")));
  EXPECT_TRUE(replay.holds_audio(AudioSource::bpm, m.id("mosaic.zoom")));
  EXPECT_FALSE(replay.holds_audio(AudioSource::mid, m.id("mosaic.zoom")));
  EXPECT_FALSE(replay.holds_audio(AudioSource::low, m.id("mosaic.rotation")));
  EXPECT_TRUE(replay.holds_audio_actions(AudioSource::beat));
  EXPECT_FALSE(replay.holds_audio_actions(AudioSource::onset));
  EXPECT_FALSE(replay.holds_audio_actions(AudioSource::low));

  // Replayed as recorded, with the cause it had live.
  ControlRouter router(m.params);
  replay.feed_until(1.0, 0, router);
  const Frame out = apply(router);
  ASSERT_EQ(out.applied.size(), 1u);
  EXPECT_EQ(out.applied[0].value, 1.5);
  EXPECT_EQ(out.applied[0].cause, audio_cause(AudioSource::low));
}

TEST(AudioControlLog, AStringCauseThatIsNoAudioSourceIsOneLineNamingIt) {
  MosaicParams m;
  const char* cases[][2] = {
      {R"({"t": 1.0, "source": "param", "name": "mosaic.zoom", "value": 1.5, "cause": "audio.bass"})",
       "log:1: unknown cause \"audio.bass\" (a line number, or audio.level, audio.low, audio.mid, audio.high, "
       "audio.onset, audio.beat, audio.bpm)"},
      {R"({"t": 1.0, "source": "action", "action": "freeze", "cause": "low"})", "log:1: unknown cause \"low\""},
      {R"({"t": 1.0, "source": "param", "name": "mosaic.zoom", "value": 1.5, "cause": "audio."})",
       "log:1: unknown cause \"audio.\""},
      {R"({"t": 1.0, "source": "param", "name": "mosaic.zoom", "value": 1.5, "cause": -3})",
       "log:1: \"cause\" must name an earlier line"},
  };
  for (const auto& c : cases) {
    std::vector<LoggedEvent> events;
    const std::string error = parse_control_log(c[0], "log", m.params, events);
    EXPECT_EQ(error.rfind(c[1], 0), 0u) << "got: " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos);
    EXPECT_TRUE(events.empty());
  }
}

// What the router's audio changes make, the writer writes and the reader reads back to the same changes.
TEST(AudioControlLog, AudioChangesLoggedReplayToTheSameValues) {
  test::TempFolder dir("audio-log-replay");
  MosaicParams live_params, replay_params;
  const auto path = dir.path() / "controls.jsonl";
  ControlRouter router(live_params.params);
  router.set_bindings(parse("[[binding]]\naudio = \"low\"\nparam = \"mosaic.zoom\"\nsmoothing = 0.03\n"
                            "[[binding]]\naudio = \"beat\"\naction = \"freeze\"\n"));
  ControlLogWriter writer;
  ASSERT_EQ(writer.open(path), "");
  std::vector<double> live_values;
  for (int frame = 0; frame < 60; ++frame) {
    for (int k = 0; k < 2; ++k) {
      audio::AudioFeatures f = block(frame * 2 + k);
      f.low = static_cast<float>(std::abs(std::sin(0.2 * (frame * 2 + k))));
      f.beat = (frame * 2 + k) % 24 == 0;
      router.hear(f);
    }
    const Frame out = apply(router);
    const double t = frame / 30.0;
    for (const AppliedChange& c : out.applied) writer.param(t, live_params.params.spec(c.id), c.value, c.cause);
    for (const Action& a : out.actions) writer.action(t, a);
    writer.frame(t);
    live_values.push_back(live_params.params.value(live_params.id("mosaic.zoom")));
  }
  writer.close();
  std::vector<LoggedEvent> events;
  ASSERT_EQ(read_control_log(path, replay_params.params, events), "");
  ControlReplay replay(std::move(events));
  ControlRouter replayer(replay_params.params);
  int actions = 0;
  for (int frame = 0; frame < 60; ++frame) {
    replay.feed_until(frame / 30.0, 0, replayer);
    const Frame out = apply(replayer);
    actions += static_cast<int>(out.actions.size());
    EXPECT_EQ(replay_params.params.value(replay_params.id("mosaic.zoom")), live_values[static_cast<std::size_t>(frame)])
        << frame;
  }
  EXPECT_EQ(actions, 5) << "the beats' freezes";
  EXPECT_TRUE(replay.holds_audio(AudioSource::low, replay_params.id("mosaic.zoom")));
  EXPECT_TRUE(replay.holds_audio_actions(AudioSource::beat));
}

// Live: the bass moves the tiles' turn and a beat taps the tempo; the log records
// both, caused by their sources; render of the log (no sound) shows the same pixels.
// (A beat's freeze or style switch is logged the same way; their replay is the
// control log's, tested with OSC in controls_test.)
TEST(AudioControlLog, ALiveShowsAudioChangesAreLoggedAndItsRenderEqualsIt) {
  test::TempFolder dir("audio-live-replay");
  const auto log = dir.path() / "controls.jsonl";
  app::SessionOptions live;
  live.input = "synth:index?frames=40";
  live.window = false;
  live.frames = 20;
  live.osc_port = -1;
  live.record_controls = log.string();
  std::vector<capture::PixelBuffer> presented;
  app::Controls* controls = nullptr;
  std::int64_t blocks = 0;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.push_back(r.target->read_back());
        if (r.k < 3 || r.k > 12) return;
        for (int i = 0; i < 3; ++i) {  // before the next frame's controls, as live's audio does
          audio::AudioFeatures f = block(blocks++);
          f.low = static_cast<float>(r.k % 5) / 4.0f;
          f.beat = r.k == 8 && i == 0;
          controls->hear(f);
        }
      },
      [&](app::Controls& c) {
        controls = &c;
        ASSERT_EQ(c.set_bindings(parse("[[binding]]\naudio = \"low\"\nparam = \"mosaic.rotation\"\nrelease = 0.02\n"
                                       "[[binding]]\naudio = \"beat\"\naction = \"tap\"\n")),
                  "");
      });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 20u);

  std::ifstream in(log);
  int audio_params = 0, audio_actions = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.find("\"cause\": \"audio.low\"") != std::string::npos) {
      ++audio_params;
      EXPECT_NE(line.find("\"source\": \"param\", \"name\": \"mosaic.rotation\""), std::string::npos) << line;
    }
    if (line.find("\"cause\": \"audio.beat\"") != std::string::npos) {
      ++audio_actions;
      EXPECT_NE(line.find("\"source\": \"action\", \"action\": \"tap\""), std::string::npos) << line;
    }
  }
  EXPECT_GE(audio_params, 8) << "one a frame while the bass moves";
  EXPECT_LE(audio_params, 11);
  EXPECT_EQ(audio_actions, 1);

  app::SessionOptions o;
  o.input = "synth:index?frames=40";
  o.controls_file = log.string();
  std::vector<capture::PixelBuffer> rendered;
  const app::SessionResult replay =
      app::run_render(o, [&](app::FrameReport& r) { rendered.push_back(r.target->read_back()); });
  ASSERT_EQ(replay.exit_code, 0) << replay.error;
  ASSERT_EQ(rendered.size(), presented.size());
  for (std::size_t k = 0; k < rendered.size(); ++k)
    EXPECT_TRUE(std::isinf(test::psnr(rendered[k], presented[k]))) << "frame " << k;
  EXPECT_FALSE(std::isinf(test::psnr(presented[2], presented[6]))) << "the sound moved the picture";
}

// The example bindings file the docs ship reads, and every parameter it
// names is one the instrument has (a renamed parameter would leave it stale).
TEST(AudioBindings, TheDocsExampleFileReadsAndNamesRealParameters) {
  const std::filesystem::path example = std::filesystem::path(CUBISM_TEST_DATA) / ".." / "docs" / "bindings.toml";
  Bindings bindings;
  ASSERT_EQ(load_bindings(example, bindings), "");
  int audio = 0, triggers = 0;
  for (const Binding& b : bindings.list) {
    if (!b.audio) continue;
    ++audio;
    if (is_trigger(*b.audio)) ++triggers;
  }
  EXPECT_GE(audio, 3) << "the example shows the audio bindings";
  EXPECT_GE(triggers, 1);
  live::AllParams all;
  ControlRouter router(all.params);
  EXPECT_EQ(router.set_bindings(bindings), "");
}

}  // namespace
}  // namespace cubism

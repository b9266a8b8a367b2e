// Every knob's travel does something (docs/architecture.md, "Time"): a
// control whose range reaches beyond what the cube holds travels only the
// part it holds (the usable range), and the past grows to what the chosen
// styles' ranges reach back, within --cube-memory.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "app/pipeline.hpp"
#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "controllers/bindings.hpp"
#include "controllers/control_router.hpp"
#include "live/shard_set.hpp"
#include "live/styles/impressionist.hpp"
#include "live/styles/mondrian.hpp"
#include "live/styles/mosaic.hpp"
#include "live/styles/shards.hpp"
#include "live/styles/timeslice.hpp"
#include "live/styles/voronoi.hpp"
#include "live/time_controls.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

// 320x240 frames take 307,200 bytes (4 a pixel): 16 MiB holds 54 of them,
// so with the look-ahead of 10 the past can grow to 54 - 1 - 10 = 43.
constexpr int kLookahead = 10;
constexpr int kMemoryPast = 43;
constexpr std::int64_t kSourceFrames = 61;
constexpr std::int64_t kShownFrame = 50;  // t - 43 and t + 10 both in the clip

std::string text_of(double value) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

app::SessionOptions knob_options(const std::string& style, std::vector<std::string> sets) {
  app::SessionOptions o;
  o.input = "synth:index?size=320x240&frames=" + std::to_string(kSourceFrames);
  o.style = style;
  o.sets = std::move(sets);
  o.lookahead = kLookahead;
  o.past = 8;
  o.cube_memory_mib = 16;
  o.presets_folder = "/nonexistent";
  o.seed = 3;
  return o;
}

// The value `unit` of the control's travel gives, as the run would map it.
double at_travel(const app::SessionOptions& options, const std::string& name, double unit, int* past = nullptr) {
  app::Prepared p;
  const std::string error = app::prepare(options, false, p);
  EXPECT_EQ(error, "");
  if (!error.empty()) return 0.0;
  if (past) *past = p.past;
  return p.params.from_control(*p.params.find(name), unit);
}

app::SessionOptions with(app::SessionOptions options, const std::string& name, double value) {
  options.sets.push_back(name + "=" + text_of(value));
  return options;
}

// Pixels (of every channel) that differ by more than a rounding.
std::int64_t differing(const capture::PixelBuffer& a, const capture::PixelBuffer& b) {
  EXPECT_EQ(a.rgb.size(), b.rgb.size());
  std::int64_t count = 0;
  for (std::size_t i = 0; i < std::min(a.rgb.size(), b.rgb.size()); ++i)
    if (std::abs(static_cast<int>(a.rgb[i]) - static_cast<int>(b.rgb[i])) > 8) ++count;
  return count;
}

// ---- the usable range and its mapping

struct OneParam {
  live::ParamSet params;
  live::ParamId offset = params.add_real("t.offset", -120.0, 60.0, 0.0, "frames", "an offset in time");
  live::ParamId steps = params.add_integer("t.steps", 0, 30, 4, "whole frames");
  live::ParamId speed =
      params.add_real("t.speed", 0.005, 0.5, 0.02, "", "a slit's speed", live::ReadAt::slice, live::Curve::exponential);
};

TEST(UsableRange, ControlTravelEndsAtTheUsableEndsAndTheWholeRangeMapsAsBefore) {
  OneParam t;
  t.params.set_usable_range(t.offset, -43.0, 10.0);
  EXPECT_EQ(t.params.spec(t.offset).usable_min, -43.0);
  EXPECT_EQ(t.params.spec(t.offset).usable_max, 10.0);
  EXPECT_DOUBLE_EQ(t.params.from_control(t.offset, 0.0), -43.0);
  EXPECT_DOUBLE_EQ(t.params.from_control(t.offset, 1.0), 10.0);
  EXPECT_DOUBLE_EQ(t.params.from_control(t.offset, 0.5), -16.5);
  EXPECT_DOUBLE_EQ(t.params.to_control(t.offset, 10.0), 1.0);
  EXPECT_DOUBLE_EQ(t.params.to_control(t.offset, -43.0), 0.0);
  EXPECT_DOUBLE_EQ(t.params.to_control(t.offset, 60.0), 1.0);  // beyond the usable end: its end
  // Outside 0..1 and NaN as from_unit has them.
  EXPECT_DOUBLE_EQ(t.params.from_control(t.offset, 7.0), 10.0);
  EXPECT_DOUBLE_EQ(t.params.from_control(t.offset, std::nan("")), -43.0);
  // to_unit/from_unit still speak of the whole range; what they give is held to the usable range.
  EXPECT_DOUBLE_EQ(t.params.to_unit(t.offset, 0.0), 120.0 / 180.0);
  EXPECT_DOUBLE_EQ(t.params.from_unit(t.offset, 1.0), 10.0);
}

TEST(UsableRange, ValuesStayValidAsWrittenAndAreHeldToTheUsableRangeWhenApplied) {
  OneParam t;
  ASSERT_EQ(t.params.set(t.offset, 40.0), "");
  t.params.set_usable_range(t.offset, -43.0, 10.0);
  EXPECT_EQ(t.params.value(t.offset), 10.0) << "the value set before is held to the new range";
  EXPECT_EQ(t.params.check(t.offset, 60.0), "") << "a preset's 60 is still in the parameter's range";
  EXPECT_NE(t.params.check(t.offset, 61.0), "");
  ASSERT_EQ(t.params.set(t.offset, 60.0), "");
  EXPECT_EQ(t.params.value(t.offset), 10.0);
  ASSERT_EQ(t.params.set_text("t.offset=-100"), "");
  EXPECT_EQ(t.params.value(t.offset), -43.0);
  t.params.post(t.offset, 55.0);
  t.params.apply_posted();
  EXPECT_EQ(t.params.value(t.offset), 10.0);
  EXPECT_EQ(t.params.clamp(t.offset, -1e9), -43.0);
}

TEST(UsableRange, IntegersKeepToWholeNumbersInsideAndExponentialCurvesRunFromTheUsableLow) {
  OneParam t;
  t.params.set_usable_range(t.steps, 2.5, 7.5);
  EXPECT_EQ(t.params.from_control(t.steps, 0.0), 3.0);
  EXPECT_EQ(t.params.from_control(t.steps, 1.0), 7.0);
  EXPECT_EQ(t.params.clamp(t.steps, 30.0), 7.0);
  t.params.set_usable_range(t.speed, 1.0 / 43.0, 0.5);
  EXPECT_DOUBLE_EQ(t.params.from_control(t.speed, 0.0), 1.0 / 43.0);
  EXPECT_DOUBLE_EQ(t.params.from_control(t.speed, 1.0), 0.5);
  EXPECT_NEAR(t.params.from_control(t.speed, 0.5), std::sqrt(0.5 / 43.0), 1e-12);  // equal steps multiply
}

TEST(UsableRange, ACrossedOrNanRangeIsTheWholeRangeAndEndsAreCutToIt) {
  OneParam t;
  t.params.set_usable_range(t.offset, 5.0, -5.0);
  EXPECT_EQ(t.params.spec(t.offset).usable_min, -120.0);
  EXPECT_EQ(t.params.spec(t.offset).usable_max, 60.0);
  t.params.set_usable_range(t.offset, std::nan(""), 3.0);
  EXPECT_EQ(t.params.spec(t.offset).usable_min, -120.0);
  t.params.set_usable_range(t.offset, -500.0, 500.0);
  EXPECT_EQ(t.params.spec(t.offset).usable_min, -120.0);
  EXPECT_EQ(t.params.spec(t.offset).usable_max, 60.0);
}

// The controllers' 0..1 (OSC's normalised value, a MIDI CC through a binding) travel the usable range.
TEST(UsableRange, OscAndMidiTravelTheUsableRange) {
  live::ParamSet params;
  live::MosaicStyle style(1);
  style.declare(params);
  const live::ParamId offset = *params.find("mosaic.time_offset");
  params.set_usable_range(offset, -43.0, 10.0);
  controllers::ControlRouter router(params);
  controllers::Bindings bindings;
  ASSERT_EQ(controllers::parse_bindings("[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"mosaic.time_offset\"\n",
                                        "test.toml", bindings),
            "");
  ASSERT_EQ(router.set_bindings(std::move(bindings)), "");
  std::vector<controllers::AppliedChange> applied;
  std::vector<controllers::Action> actions;
  auto osc = [](const char* address, double number) {
    controllers::DeviceEvent e;
    e.kind = controllers::DeviceKind::osc;
    e.address.assign(address);
    e.arguments[0].type = 'f';
    e.arguments[0].number = number;
    e.argument_count = 1;
    return e;
  };
  auto cc = [](int value) {
    controllers::DeviceEvent e;
    e.kind = controllers::DeviceKind::midi;
    e.device.assign("cubism");
    for (int b : {0xB0, 20, value}) e.bytes[e.byte_count++] = static_cast<std::uint8_t>(b);
    return e;
  };
  router.handle(osc("/cubism/mosaic/time_offset", 1.0), -1, 0);
  router.apply(0, applied, actions);
  EXPECT_EQ(params.value(offset), 10.0);
  router.handle(osc("/cubism/mosaic/time_offset", 0.0), -1, 0);
  router.apply(0, applied, actions);
  EXPECT_EQ(params.value(offset), -43.0);
  router.handle(osc("/cubism/mosaic/time_offset/raw", 60.0), -1, 0);  // raw: in the parameter's units, held
  router.apply(0, applied, actions);
  EXPECT_EQ(params.value(offset), 10.0);
  // The CC picks the value up at the top (soft takeover), then sweeps down to 0.
  for (int value : {127, 0}) {
    router.handle(cc(value), -1, 0);
    router.apply(0, applied, actions);
    EXPECT_EQ(params.value(offset), value == 0 ? -43.0 : 10.0) << "CC " << value;
  }
}

// ---- each style's time controls

struct Declared {
  live::ParamSet params;
  live::TimesliceStyle timeslice{1};
  live::MosaicStyle mosaic{1};
  live::ShardsStyle shards{1};
  std::vector<live::TimeControl> controls;
  Declared(int past, int lookahead, double aspect) {
    timeslice.declare(params);
    mosaic.declare(params);
    shards.declare(params);
    for (const live::Style* style : std::initializer_list<const live::Style*>{&timeslice, &mosaic, &shards})
      style->time_controls(params, aspect, controls);
    live::fit_usable_ranges(controls, params, past, lookahead);
  }
  const live::ParamSpec& spec(const char* name) const { return params.spec(*params.find(name)); }
};

TEST(TimeControls, EveryTimeOffsetTravelsFromThePastToTheLookahead) {
  const Declared d(43, 10, 4.0 / 3.0);
  ASSERT_EQ(d.controls.size(), 7u);
  for (const char* name : {"mosaic.time_offset", "shards.time_offset", "timeslice.tilt_x", "timeslice.tilt_y"}) {
    EXPECT_EQ(d.spec(name).usable_min, -43.0) << name;
    EXPECT_EQ(d.spec(name).usable_max, 10.0) << name;
  }
  // Per width to the focus line: at most the 4:3 output's diagonal, 1.25 widths.
  EXPECT_DOUBLE_EQ(d.spec("shards.time_by_distance").usable_min, -43.0 / 1.25);
  EXPECT_DOUBLE_EQ(d.spec("shards.time_by_distance").usable_max, 10.0 / 1.25);
  // Per width from the centre (0.5, 0.5) to a corner: hypot(0.5, 0.375) = 0.625 widths.
  EXPECT_DOUBLE_EQ(d.spec("timeslice.slope").usable_min, -60.0);  // its whole low end: 37.5 frames back
  EXPECT_DOUBLE_EQ(d.spec("timeslice.slope").usable_max, 10.0 / 0.625);
  // The slit's trace reaches 1/speed frames back.
  EXPECT_DOUBLE_EQ(d.spec("timeslice.slit_speed").usable_min, 1.0 / 43.0);
  EXPECT_DOUBLE_EQ(d.spec("timeslice.slit_speed").usable_max, 0.5);
  // Not time controls: untouched.
  EXPECT_EQ(d.spec("timeslice.amplitude").usable_max, 30.0);
  EXPECT_EQ(d.spec("mosaic.zoom").usable_min, 0.25);
}

TEST(TimeControls, TheRangesReachBackAsFarAsTheirLowEnds) {
  const Declared d(43, 10, 4.0 / 3.0);
  auto past_of = [&](const char* name) {
    for (const live::TimeControl& control : d.controls)
      if (d.params.spec(control.id).name == name) return live::past_for_range(control, d.params);
    ADD_FAILURE() << "no time control " << name;
    return -1.0;
  };
  EXPECT_DOUBLE_EQ(past_of("mosaic.time_offset"), 120.0);
  EXPECT_DOUBLE_EQ(past_of("shards.time_offset"), 60.0);
  EXPECT_DOUBLE_EQ(past_of("shards.time_by_distance"), 75.0);
  EXPECT_DOUBLE_EQ(past_of("timeslice.tilt_x"), 60.0);
  EXPECT_DOUBLE_EQ(past_of("timeslice.slope"), 37.5);
  EXPECT_DOUBLE_EQ(past_of("timeslice.slit_speed"), 200.0);
}

TEST(TimeControls, NoLookaheadLeavesTheFutureOutAndNoPastTheSlowSlits) {
  const Declared d(0, 0, 16.0 / 9.0);
  EXPECT_EQ(d.spec("mosaic.time_offset").usable_min, 0.0);
  EXPECT_EQ(d.spec("mosaic.time_offset").usable_max, 0.0);
  EXPECT_EQ(d.spec("timeslice.slit_speed").usable_min, 0.5);
}

// Controls that reach ahead (and back) by their size, not by an offset:
// before, voronoi.slab's travel above L and impressionist.taper's above
// L - 1 showed the same pictures.
struct Sized {
  live::ParamSet params;
  live::VoronoiStyle voronoi{1};
  live::ImpressionistStyle impressionist{1};
  live::MondrianStyle mondrian{1};
  std::vector<live::TimeControl> controls;
  Sized(int past, int lookahead) {
    voronoi.declare(params);
    impressionist.declare(params);
    mondrian.declare(params);
    for (const live::Style* style : std::initializer_list<const live::Style*>{&voronoi, &impressionist, &mondrian})
      style->time_controls(params, 4.0 / 3.0, controls);
    live::fit_usable_ranges(controls, params, past, lookahead);
  }
  const live::ParamSpec& spec(const char* name) const { return params.spec(*params.find(name)); }
  double past_of(const char* name) const {
    for (const live::TimeControl& control : controls)
      if (params.spec(control.id).name == name) return live::past_for_range(control, params);
    ADD_FAILURE() << "no time control " << name;
    return -1.0;
  }
};

TEST(TimeControls, TheSlabTheTaperAndTheFadeEndWhereTheCubeDoes) {
  const Sized wide(43, 10);
  ASSERT_EQ(wide.controls.size(), 3u);
  // The slab: seeds either side of t, drawn no further than L ahead.
  EXPECT_EQ(wide.spec("voronoi.slab").usable_min, 1.0);
  EXPECT_EQ(wide.spec("voronoi.slab").usable_max, 10.0);
  // The taper: a stroke's end is known L - 1 frames before its last sample shows.
  EXPECT_EQ(wide.spec("impressionist.taper").usable_min, 0.0);
  EXPECT_EQ(wide.spec("impressionist.taper").usable_max, 9.0);
  // The fade: ceil(fade / 2) + 1 frames ahead: 18 frames fit L = 10, the whole 12.
  EXPECT_EQ(wide.spec("mondrian.fade").usable_max, 12.0);
  EXPECT_DOUBLE_EQ(wide.past_of("voronoi.slab"), 30.0);
  EXPECT_DOUBLE_EQ(wide.past_of("impressionist.taper"), 0.0);
  EXPECT_DOUBLE_EQ(wide.past_of("mondrian.fade"), 0.0);

  const Sized short_lookahead(43, 4);
  EXPECT_EQ(short_lookahead.spec("voronoi.slab").usable_max, 4.0);
  EXPECT_EQ(short_lookahead.spec("impressionist.taper").usable_max, 3.0);
  EXPECT_EQ(short_lookahead.spec("mondrian.fade").usable_max, 6.0);
  // The slab's back half ends at the past.
  EXPECT_EQ(Sized(3, 10).spec("voronoi.slab").usable_max, 3.0);
  // No look-ahead: the ends nearest the cube.
  const Sized none(43, 0);
  EXPECT_EQ(none.spec("voronoi.slab").usable_max, 1.0);
  EXPECT_EQ(none.spec("impressionist.taper").usable_max, 0.0);
  EXPECT_EQ(none.spec("mondrian.fade").usable_max, 0.0);
  // Not time controls: untouched.
  EXPECT_EQ(wide.spec("voronoi.seeds").usable_max, 512.0);
  EXPECT_EQ(wide.spec("impressionist.spacing").usable_max, 32.0);
}

// ---- the past's growth

TEST(PastGrowth, GrowsToWhatTheRangesNeedWithinTheMemoryAndSaysWhy) {
  const live::PastChoice grown = live::choose_past(60, 120, "mosaic.time_offset's range", 10, 21845, "--cube-memory 1024 MiB");
  EXPECT_EQ(grown.past, 120);
  EXPECT_FALSE(grown.cut);
  EXPECT_NE(grown.line.find("past: 120 frames, grown from --past 60 for mosaic.time_offset's range"), std::string::npos)
      << grown.line;
  const live::PastChoice cut = live::choose_past(8, 120, "mosaic.time_offset's range", 10, 54, "--cube-memory 16 MiB");
  EXPECT_EQ(cut.past, 43);
  EXPECT_TRUE(cut.cut);
  EXPECT_NE(cut.line.find("past: 43 frames, not the 120 mosaic.time_offset's range needs: --cube-memory 16 MiB holds 54"),
            std::string::npos)
      << cut.line;
  // --past is kept, even beyond the limit: the limit bounds the growth only.
  EXPECT_EQ(live::choose_past(60, 120, "x", 10, 20, "m").past, 60);
  const live::PastChoice enough = live::choose_past(60, 30, "voronoi as set", 10, 1000, "m");
  EXPECT_EQ(enough.past, 60);
  EXPECT_EQ(enough.line, "past: 60 frames (--past; voronoi as set needs 30)");
}

TEST(PastGrowth, PrepareGrowsTheCubesPastForTheChosenStyles) {
  struct Case {
    const char* style;
    const char* style_b;
    int past;
  };
  for (const Case c : {Case{"mosaic", "", 120}, Case{"shards", "", 75}, Case{"timeslice", "", 200},
                       Case{"voronoi", "", 60}, Case{"voronoi", "mosaic", 120}}) {
    app::SessionOptions options = knob_options(c.style, {});
    options.input = "synth:index?size=128x96&frames=5";  // 4:3, as the shards' 75 assumes
    options.past = 60;
    options.cube_memory_mib = 1024;
    options.style_b = c.style_b;
    app::Prepared p;
    ASSERT_EQ(app::prepare(options, false, p), "");
    EXPECT_EQ(p.past, c.past) << c.style << " " << c.style_b;
    EXPECT_EQ(app::engine_options_for(options, p).past, c.past);
    // Layer b's controls travel the same cube.
    EXPECT_EQ(p.params.spec(*p.params.find("b.mosaic.time_offset")).usable_min, std::max(-120, -c.past));
  }
}

// An installation's scenes keep its configured past; their travel fits it.
TEST(PastGrowth, WithoutGrowthTheCubeHoldsThePastAskedFor) {
  app::SessionOptions options = knob_options("mosaic", {});
  options.grow_past = false;
  options.past = 30;
  app::Prepared p;
  ASSERT_EQ(app::prepare(options, false, p), "");
  EXPECT_EQ(p.past, 30);
  EXPECT_EQ(p.params.spec(*p.params.find("mosaic.time_offset")).usable_min, -30.0);
}

TEST(PastGrowth, TheMemoryLimitStopsItWithOneLine) {
  const app::SessionOptions options = knob_options("mosaic", {});
  app::Prepared p;
  testing::internal::CaptureStderr();
  const std::string error = app::prepare(options, false, p);
  const std::string said = testing::internal::GetCapturedStderr();
  ASSERT_EQ(error, "");
  EXPECT_EQ(p.past, kMemoryPast);
  EXPECT_NE(said.find("past: 43 frames, not the 120 mosaic.time_offset's range needs: --cube-memory 16 MiB at 320x240 "
                      "holds 54 frames"),
            std::string::npos)
      << said;
  EXPECT_EQ(p.params.spec(*p.params.find("mosaic.time_offset")).usable_min, -43.0);
  EXPECT_EQ(p.params.spec(*p.params.find("mosaic.time_offset")).usable_max, 10.0);
}

TEST(PastGrowth, ACubeMemoryOutOfRangeIsBadInput) {
  app::SessionOptions options = knob_options("mosaic", {});
  options.cube_memory_mib = 3;
  EXPECT_EQ(app::check_options(options), "--cube-memory 3: must be 16..1048576 MiB");
}

// ---- on a real run: every part of the travel shows something else

struct Knob {
  const char* style;
  const char* name;
  std::vector<std::string> sets;  // the rest at rest: one knob's own reach
  int past = kMemoryPast;         // the past the style's ranges grow the cube to
};

const std::vector<std::string> kMosaicIdentity = {
    "mosaic.grid_x=1",       "mosaic.grid_y=1",       "mosaic.scale=1",        "mosaic.scale.var=0",
    "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0",
    "mosaic.time_offset.var=0", "mosaic.texture=none"};

std::vector<Knob> knobs() {
  return {{"mosaic", "mosaic.time_offset", kMosaicIdentity},
          {"shards", "shards.time_offset", {"shards.time_offset.var=0"}},
          {"shards", "shards.time_by_distance", {"shards.time_offset.var=0", "shards.time_offset=0"}},
          {"timeslice", "timeslice.tilt_x", {}},
          {"timeslice", "timeslice.tilt_y", {"timeslice.tilt_x=0"}},
          {"timeslice", "timeslice.slope", {"timeslice.tilt_x=0"}},
          {"timeslice", "timeslice.slit_speed", {"timeslice.mode=slit"}},
          {"voronoi", "voronoi.slab", {}, 30},
          {"impressionist", "impressionist.taper", {"impressionist.length=0.12", "impressionist.width=0.06"}, 8}};
}

// Before, the last tenth of mosaic.time_offset's travel (42 .. 60 frames
// ahead, the look-ahead 10) showed the same picture, and so did much of the others'.
TEST(KnobTravel, TheEndsAndTheirNeighboursGiveDifferentPictures) {
  for (const Knob& knob : knobs()) {
    const app::SessionOptions options = knob_options(knob.style, knob.sets);
    std::vector<capture::PixelBuffer> shown;
    for (const double unit : {0.0, 0.1, 0.9, 1.0}) {
      int past = 0;
      const double value = at_travel(options, knob.name, unit, &past);
      EXPECT_EQ(past, knob.past) << knob.name;
      app::SessionOptions run = with(options, knob.name, value);
      run.frames = kShownFrame + 1;
      shown.push_back(test::rendered_frame(run, kShownFrame));
      ASSERT_FALSE(shown.back().rgb.empty()) << knob.name << " at " << unit;
    }
    EXPECT_GT(differing(shown[0], shown[3]), 100) << knob.name << ": the low and high ends";
    EXPECT_GT(differing(shown[0], shown[1]), 100) << knob.name << ": the low end and a tenth above it";
    EXPECT_GT(differing(shown[2], shown[3]), 100) << knob.name << ": the high end and a tenth below it";
  }
}

// A tile reads t + the offset the travel promises: the look-ahead at the
// top, the past as grown (within the memory) at the bottom.
TEST(KnobTravel, MosaicsTravelEndsReadTheFramesAtTheEndsOfTheCube) {
  const app::SessionOptions options = knob_options("mosaic", kMosaicIdentity);
  for (const double unit : {0.0, 1.0}) {
    const double value = at_travel(options, "mosaic.time_offset", unit);
    EXPECT_EQ(value, unit == 0.0 ? -kMemoryPast : kLookahead);
    app::SessionOptions run = with(options, "mosaic.time_offset", value);
    run.frames = kShownFrame + 1;
    std::int64_t checked = 0;
    const app::SessionResult result = app::run_render(run, [&](app::FrameReport& report) {
      if (unit == 0.0 && report.k < kMemoryPast) return;  // before the cube holds 43 frames back
      const capture::IndexReading reading = test::read_index(report.target->read_back());
      ASSERT_TRUE(reading.ok) << "output frame " << report.k;
      EXPECT_EQ(reading.rounded, report.k + static_cast<std::int64_t>(value)) << "output frame " << report.k;
      ++checked;
    });
    ASSERT_EQ(result.exit_code, 0) << result.error;
    EXPECT_GT(checked, 5);
  }
}

// A shard reads t + the offset: t + L at the top, t - past at the bottom.
TEST(KnobTravel, ShardsTravelEndsReadTheFramesAtTheEndsOfTheCube) {
  live::ParamSet params;
  live::ShardsStyle style(1);
  style.declare(params);
  std::vector<live::TimeControl> controls;
  style.time_controls(params, 4.0 / 3.0, controls);
  live::fit_usable_ranges(controls, params, kMemoryPast, kLookahead);
  const live::ParamId offset = *params.find("shards.time_offset");
  ASSERT_EQ(params.set_text("shards.time_offset.var=0"), "");
  const double t = static_cast<double>(kShownFrame);
  const live::SliceContext context{kShownFrame - kMemoryPast, kShownFrame + kLookahead, 320, 240, 320, 240};
  for (const double unit : {0.0, 1.0}) {
    ASSERT_EQ(params.set(offset, params.from_control(offset, unit)), "");
    live::ParamSnapshot snapshot;
    params.snapshot(snapshot);
    live::SliceBatch batch;
    style.slice(t, snapshot, context, batch);
    ASSERT_FALSE(batch.polygons.empty());
    for (const auto& polygon : batch.polygons)
      EXPECT_EQ(polygon.source_time, unit == 0.0 ? t - kMemoryPast : t + kLookahead) << "at " << unit;
  }
}

// At the top of tilt_x's travel the right edge shows t + L, the columns
// between the frames on the way there: nothing held at the newest frame.
TEST(KnobTravel, TimeslicesTopTiltReachesTheLookaheadAtTheRightEdge) {
  const app::SessionOptions options = knob_options("timeslice", {});
  const double value = at_travel(options, "timeslice.tilt_x", 1.0);
  EXPECT_EQ(value, kLookahead);
  app::SessionOptions run = with(options, "timeslice.tilt_x", value);
  run.frames = kShownFrame + 1;
  const capture::PixelBuffer shown = test::rendered_frame(run, kShownFrame);
  ASSERT_EQ(shown.width, 320);

  std::string error;
  auto source = capture::make_source(options.input, {}, error);
  ASSERT_TRUE(source) << error;
  ASSERT_EQ(source->open(), "");
  std::vector<capture::PixelBuffer> frames;
  for (std::int64_t i = 0; i < kSourceFrames; ++i) frames.push_back(*source->next(std::chrono::seconds(5)).frame.pixels);

  double worst = 0.0;
  for (int x = 0; x < shown.width; ++x) {
    const double s = static_cast<double>(kShownFrame) + value * (x + 0.5) / shown.width;
    const auto f = static_cast<std::size_t>(std::floor(s));
    const double w = s - static_cast<double>(f);
    const std::size_t g = std::min(f + 1, frames.size() - 1);
    double column = 0.0;
    for (int y = 0; y < shown.height; ++y)
      for (int c = 0; c < 3; ++c)
        column += std::abs(shown.pixel(x, y)[c] - ((1.0 - w) * frames[f].pixel(x, y)[c] + w * frames[g].pixel(x, y)[c]));
    worst = std::max(worst, column / (3.0 * shown.height));
  }
  EXPECT_LT(worst, 1.5) << "the worst column's mean difference, 0..255";
}

}  // namespace
}  // namespace cubism

// Cubist shards: the arrangement's properties over random and degenerate
// line sets, keyframe interpolation, the shard set file, what a shard
// shows (identity, time offset), golden images.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include <glm/geometric.hpp>

#include "app/session.hpp"
#include "capture/synthetic_source.hpp"
#include "live/arrangement.hpp"
#include "live/edge_snap.hpp"
#include "live/shard_set.hpp"
#include "live/style.hpp"
#include "live/styles/shards.hpp"
#include "live/param_set.hpp"
#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "render/render_target.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

double cross(glm::dvec2 u, glm::dvec2 v) { return u.x * v.y - u.y * v.x; }

// Every polygon convex and counter-clockwise, of positive area, its
// centroid inside; together they tile the rectangle.
void expect_a_tiling(const live::Arrangement& a, double width, double height, const std::string& what) {
  double total = 0.0;
  for (const live::ArrangementPolygon& p : a.polygons) {
    ASSERT_GE(p.count, 3u) << what;
    EXPECT_GT(p.area, 1e-10 * width * height) << what << ": a (near) zero-area shard";
    total += p.area;
    const glm::dvec2* v = a.vertices.data() + p.first;
    for (std::uint32_t i = 0; i < p.count; ++i) {
      const glm::dvec2 e1 = v[(i + 1) % p.count] - v[i], e2 = v[(i + 2) % p.count] - v[(i + 1) % p.count];
      EXPECT_GE(cross(e1, e2), -1e-12 * (width + height)) << what << ": a reflex or clockwise corner";
      // The centroid lies left of (or on) every edge.
      EXPECT_GE(cross(e1, p.centroid - v[i]), -1e-12 * (width + height)) << what << ": centroid outside";
    }
  }
  EXPECT_NEAR(total, width * height, 1e-6 * width * height) << what << ": gaps or overlaps";
}

TEST(Arrangement, SimpleCasesGiveTheExpectedPieces) {
  live::Arrangement a;
  live::arrange({}, 4.0, 3.0, a);
  EXPECT_EQ(a.polygons.size(), 1u);
  live::arrange({{{2.0, 0.0}, {2.0, 3.0}}, {{0.0, 1.5}, {4.0, 1.5}}}, 4.0, 3.0, a);  // a cross
  EXPECT_EQ(a.polygons.size(), 4u);
  for (const auto& p : a.polygons) EXPECT_NEAR(p.area, 3.0, 1e-12);
  // Three lines through one point: six pieces; the same line twice: no more.
  const std::vector<live::ArrangementLine> star = {
      {{2.0, 0.0}, {2.0, 3.0}}, {{0.0, 0.0}, {4.0, 3.0}}, {{0.0, 3.0}, {4.0, 0.0}}, {{0.0, 0.0}, {4.0, 3.0}}};
  live::arrange(star, 4.0, 3.0, a);
  EXPECT_EQ(a.polygons.size(), 6u);
  expect_a_tiling(a, 4.0, 3.0, "star");
  // A line along the rectangle's edge, or outside it, cuts nothing.
  live::arrange({{{0.0, 0.0}, {4.0, 0.0}}, {{-1.0, -1.0}, {-1.0, 5.0}}}, 4.0, 3.0, a);
  EXPECT_EQ(a.polygons.size(), 1u);
}

TEST(Arrangement, RandomAndDegenerateLineSetsAlwaysTileTheFrame) {
  std::mt19937 random(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double width = 4.0 / 3.0, height = 1.0;
  for (int trial = 0; trial < 300; ++trial) {
    const int count = 1 + static_cast<int>(unit(random) * 64);
    std::vector<live::ArrangementLine> lines;
    const glm::dvec2 hub(unit(random) * width, unit(random) * height);
    for (int i = 0; i < count; ++i) {
      const double kind = unit(random);
      const double angle = unit(random) * 3.14159265358979;
      const glm::dvec2 d(std::cos(angle), std::sin(angle));
      if (kind < 0.3) {
        lines.push_back({hub, hub + d});  // many through one point
      } else if (kind < 0.45 && !lines.empty()) {
        lines.push_back(lines[static_cast<std::size_t>(unit(random) * lines.size())]);  // a duplicate
      } else if (kind < 0.6 && !lines.empty()) {
        const live::ArrangementLine& other = lines.back();  // a parallel
        const glm::dvec2 along = other.b - other.a, shift(-along.y * 0.01, along.x * 0.01);
        lines.push_back({other.a + shift, other.b + shift});
      } else if (kind < 0.65 && !lines.empty()) {
        const live::ArrangementLine& other = lines.back();  // nearly the same: turned by 1e-13 about its point a
        const glm::dvec2 along = other.b - other.a;
        const double c = std::cos(1e-13), s = std::sin(1e-13);
        lines.push_back({other.a, other.a + glm::dvec2(c * along.x - s * along.y, s * along.x + c * along.y)});
      } else if (kind < 0.75) {
        lines.push_back({{0.0, 0.0}, {unit(random) * width, height}});  // through a corner
      } else {
        const glm::dvec2 p(unit(random) * width, unit(random) * height);
        lines.push_back({p, p + d});
      }
    }
    live::Arrangement a;
    live::arrange(lines, width, height, a);
    expect_a_tiling(a, width, height, "trial " + std::to_string(trial) + " (" + std::to_string(count) + " lines)");
    if (HasFailure()) return;
  }
}

TEST(ShardSet, LinesAreLinearBetweenKeyframesAndExactAtThem) {
  live::SweptLine line;
  line.keys = {{0.0, {0.0, 0.0}, {1.0, 0.0}}, {10.0, {0.2, 0.4}, {1.0, 1.0}}, {30.0, {0.6, 0.4}, {0.0, 1.0}}};
  for (const live::LineKey& k : line.keys) {
    EXPECT_EQ(line.at(k.t).a, k.a);
    EXPECT_EQ(line.at(k.t).b, k.b);
  }
  EXPECT_NEAR(line.at(5.0).a.x, 0.1, 1e-15);
  EXPECT_NEAR(line.at(5.0).b.y, 0.5, 1e-15);
  EXPECT_NEAR(line.at(25.0).a.x, 0.5, 1e-15);
  EXPECT_NEAR(line.at(25.0).b.x, 0.25, 1e-15);
  EXPECT_EQ(line.at(-3.0).a, line.keys.front().a);  // held beyond the ends
  EXPECT_EQ(line.at(99.0).b, line.keys.back().b);
  live::SweptEllipse ellipse;
  ellipse.keys = {{0.0, {0.5, 0.5}, {0.1, 0.2}, 0.0}, {4.0, {0.7, 0.5}, {0.3, 0.2}, 90.0}};
  EXPECT_NEAR(ellipse.at(1.0).centre.x, 0.55, 1e-15);
  EXPECT_NEAR(ellipse.at(1.0).angle, 22.5, 1e-12);
  // Seconds and a period: 8 s loops, at 25 fps frame 250 is 2 s in.
  live::ShardSet set;
  set.unit = live::ShardSet::Unit::seconds;
  set.period = 8.0;
  EXPECT_NEAR(set.local_time(250.0, 25.0), 2.0, 1e-12);
  // Beats follow the tempo clock, looping too.
  set.unit = live::ShardSet::Unit::beats;
  set.period = 4.0;
  EXPECT_NEAR(set.local_time(250.0, 25.0, 9.5), 1.5, 1e-12);
}

TEST(ShardSet, TheFileRoundTripsAndABadOneSaysWhatIsWrong) {
  test::TempFolder folder("shards");
  const live::ShardSet example = live::ShardSet::example();
  ASSERT_EQ(example.save(folder.path() / "set.json"), "");
  live::ShardSet loaded;
  ASSERT_EQ(live::ShardSet::load(folder.path() / "set.json", loaded), "");
  EXPECT_EQ(loaded.to_json(), example.to_json());
  ASSERT_EQ(loaded.lines.size(), example.lines.size());
  EXPECT_EQ(loaded.lines[2].keys[1].b, example.lines[2].keys[1].b) << "doubles exactly";
  // The committed examples load.
  for (const char* name : {"shards-street.json", "shards-live.json"})
    EXPECT_EQ(live::ShardSet::load(test::recordings_folder() / name, loaded), "") << name;

  const std::vector<std::pair<std::string, std::string>> bad = {
      {R"({"lines": [{"keys": [{"t": 0, "a": [0, 0]}]}]})", "lines[0].keys[0].b: expected [x, y]"},
      {R"({"lnes": []})", "unknown key \"lnes\""},
      {R"({"lines": [{"keys": [{"t": 1, "a": [0, 0], "b": [1, 1]}, {"t": 1, "a": [0, 1], "b": [1, 0]}]}]})",
       "two keyframes at t 1"},
      {R"({"time_unit": "bars"})", "time_unit \"bars\""},
      {R"({"ellipses": [{"keys": [{"t": 0, "centre": [0.5, 0.5], "axes": [0, 0.1]}]}]})", "axes must be above 0"},
      {"[1, 2", "not JSON"},
      // Found by the fuzzer: a focus beyond int was cast before it was checked (undefined).
      {R"({"focus": 3.3e32, "lines": [{"keys": [{"t": 0, "a": [0.5, 0], "b": [0.5, 1]}]}]})", "focus 3.3e+32: no such line"},
      {R"({"focus": 0.5, "lines": [{"keys": [{"t": 0, "a": [0.5, 0], "b": [0.5, 1]}]}]})", "focus 0.5: no such line"}};
  for (const auto& [text, message] : bad) {
    live::ShardSet out = example;
    const std::string error = live::ShardSet::parse(text, out);
    EXPECT_NE(error.find(message), std::string::npos) << text << " -> " << error;
    EXPECT_EQ(out.to_json(), example.to_json()) << "a bad file changes nothing";
  }
  std::ofstream(folder.path() / "broken.json") << "{\"lines\": 3}";
  const test::CommandResult run = test::run_cubism("render --input synth:ball?frames=3 --style shards --shards '" +
                                                   (folder.path() / "broken.json").string() + "' --out '" +
                                                   (folder.path() / "x.mp4").string() + "'");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("\"lines\" must be an array"), std::string::npos) << run.output;
}

// An editor asks a style for what it may edit, not for its type or name:
// the shards style offers its set, and an edit through it is what it draws.
TEST(ShardsStyle, OffersItsShardSetToAnEditorAndNoOtherStyleOffersOne) {
  for (const live::StyleEntry& entry : live::style_catalog()) {
    const std::unique_ptr<live::Style> style = entry.make(7);
    EXPECT_EQ(style->editing() != nullptr, entry.name == "shards") << entry.name;
  }
  live::ShardsStyle shards(7);
  live::ShardSetEditing* editing = static_cast<live::Style&>(shards).editing();
  ASSERT_NE(editing, nullptr);
  live::ShardSet set = editing->shards();
  ASSERT_FALSE(set.lines.empty());
  set.lines.pop_back();
  editing->set_shards(set);
  EXPECT_EQ(shards.shards().to_json(), set.to_json());
}

// A controller holds an endpoint: the cut then runs through the handle.
TEST(ShardsStyle, AHandleMovesALinesEndpoint) {
  live::ParamSet params;
  live::ShardsStyle style(1);
  style.declare(params);
  live::ShardSet set;
  set.add_line(0.0, {0.5, 0.0}, {0.5, 1.0});
  style.set_shards(set);
  for (const char* assignment : {"shards.handle_line=0", "shards.handle_end=a", "shards.handle_x=0.2", "shards.handle_y=0.3",
                                 "shards.outline=0"})
    ASSERT_EQ(params.set_text(assignment), "");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::SliceBatch batch;
  style.slice(0.0, snapshot, {0, 0, 320, 240, 320, 240}, batch);
  ASSERT_EQ(batch.polygons.size(), 2u);
  // Every vertex inside the frame lies on the line from the handle (0.2, 0.3) to b (0.5, 1).
  const glm::dvec2 a(0.2, 0.3), b(0.5, 1.0);
  int on_cut = 0;
  for (const glm::vec2 v : batch.polygon_vertices) {
    const bool edge = v.x <= 1e-6f || v.x >= 1.0f - 1e-6f || v.y <= 1e-6f || v.y >= 1.0f - 1e-6f;
    const glm::dvec2 p(v.x, v.y);
    const double off = std::abs(cross(b - a, p - a)) / glm::length(b - a);
    if (!edge) ADD_FAILURE() << "a vertex inside the frame";
    if (off < 1e-5) ++on_cut;
  }
  EXPECT_EQ(on_cut, 4) << "the cut's two ends, in each of the two shards";
}

TEST(ShardsStyle, ALineFollowsTheFlowSinceItsKeyframe) {
  live::ParamSet params;
  live::ShardsStyle style(1);
  style.declare(params);
  live::declare_analysis_params(params);
  live::ShardSet set;
  set.add_line(0.0, {0.2, 0.0}, {0.6, 1.0});
  style.set_shards(set);
  ASSERT_EQ(params.set_text("shards.follow_flow=1"), "");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::EngineOptions options;
  options.lookahead = 4;
  options.past = 30;
  live::Engine engine(test::open_source("synth:pan?size=320x240&frames=40", false), {&style}, 0, params, options);
  engine.publish_params(snapshot);
  engine.step_until(30);
  const live::SliceContext context{engine.cube().oldest(), engine.cube().newest(), 320, 240, 320, 240};
  // synth:pan moves 2 px right and 1 px down a frame: in 20 frames 40 and 20 px.
  const live::LineKey at20 = style.line_at(0, 20.0, snapshot, context);
  EXPECT_NEAR((at20.a.x - 0.2) * 320.0, 40.0, 0.5 * 20);
  EXPECT_NEAR(at20.a.y * 240.0, 20.0, 0.5 * 20);
  EXPECT_NEAR((at20.b.x - at20.a.x) * 320.0, 0.4 * 320.0, 1e-6) << "moved, not turned";
  ASSERT_EQ(params.set_text("shards.follow_flow=0"), "");
  params.snapshot(snapshot);
  EXPECT_EQ(style.line_at(0, 20.0, snapshot, context).a, glm::dvec2(0.2, 0.0));
}

// A frame dark left of the line x = 0.40 + 0.15 y and bright right of it.
capture::PixelBuffer slanted_edge(int width, int height) {
  capture::PixelBuffer frame;
  frame.resize(width, height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double edge = (0.40 + 0.15 * (y + 0.5) / height) * width;
      const std::uint8_t v = x + 0.5 < edge ? 40 : 200;
      std::uint8_t* p = frame.pixel(x, y);
      p[0] = p[1] = p[2] = v;
    }
  return frame;
}

TEST(EdgeSnap, ALineNearAnEdgeLandsOnItAndAFlatFrameLeavesItBe) {
  const capture::PixelBuffer frame = slanted_edge(320, 240);
  const live::LineKey near{7.0, {0.37, 0.0}, {0.58, 1.0}};  // 10 px left at the top, 10 px right at the bottom
  const live::LineKey snapped = live::snap_to_edge(frame, near);
  EXPECT_EQ(snapped.t, 7.0);
  // Where the snapped line crosses the top and bottom rows, in pixels from the edge.
  auto x_at = [&](double y) { return (snapped.a.x + (snapped.b.x - snapped.a.x) * (y - snapped.a.y) / (snapped.b.y - snapped.a.y)) * 320.0; };
  EXPECT_NEAR(x_at(0.0), 0.40 * 320.0, 1.0);
  EXPECT_NEAR(x_at(1.0), 0.55 * 320.0, 1.0);
  EXPECT_GT(live::contrast_across(frame, snapped.a, snapped.b), 100.0);
  EXPECT_LT(live::contrast_across(frame, near.a, near.b), 20.0);
  // Out of reach (the edge is 90 px and more away; the reach is 0.05 of 320 = 16 px): it stays.
  const live::LineKey far{0.0, {0.10, 0.0}, {0.20, 1.0}};
  const live::LineKey kept = live::snap_to_edge(frame, far);
  EXPECT_EQ(kept.a, far.a);
  EXPECT_EQ(kept.b, far.b);
  capture::PixelBuffer flat;
  flat.resize(320, 240);
  std::fill(flat.rgb.begin(), flat.rgb.end(), std::uint8_t{90});
  EXPECT_EQ(live::snap_to_edge(flat, near).a, near.a);
}

// Every output frame of a shards render.
std::vector<capture::PixelBuffer> render_shards(const std::string& input, const std::string& shards,
                                                const std::vector<std::string>& sets, int frames, int width = 0,
                                                int height = 0, const std::string& input2 = "") {
  app::SessionOptions o = test::street_options("shards", sets, frames);
  o.input = input;
  o.input2 = input2;
  o.shards_file = shards;
  o.width = width;
  o.height = height;
  return test::rendered_frames(o);
}

const std::vector<std::string> kPlain = {"shards.zoom=1", "shards.zoom.var=0", "shards.time_offset=0",
                                         "shards.time_offset.var=0", "shards.outline=0"};

TEST(ShardsRender, NoLinesAtZoomOneAndNoOffsetIsTheInputAndOffsetsShowTheirFrame) {
  test::TempFolder folder("shards-render");
  std::ofstream(folder.path() / "none.json") << R"({"lines": []})";
  const std::string none = (folder.path() / "none.json").string();
  const std::string clip = (test::recordings_folder() / "testsrc-320x240.mp4").string();
  const auto frames = render_shards(clip, none, kPlain, 8);
  ASSERT_EQ(frames.size(), 8u);
  std::string error;
  auto source = capture::make_source(clip, {}, error);
  ASSERT_TRUE(source) << error;
  ASSERT_EQ(source->open(), "");
  for (int k = 0; k < 8; ++k) {
    const capture::NextResult next = source->next(std::chrono::seconds(5));
    ASSERT_EQ(next.status, capture::NextStatus::frame);
    EXPECT_GT(test::psnr(frames[static_cast<std::size_t>(k)], *next.frame.pixels), 35.0) << "frame " << k;
  }
  // A time offset of -5: output frame k shows input frame k - 5 (the index pattern reads it back).
  std::vector<std::string> sets = kPlain;
  sets.push_back("shards.time_offset=-5");
  const auto shifted = render_shards("synth:index?frames=20", none, sets, 20);
  for (std::size_t k = 0; k < shifted.size(); ++k) {
    const capture::IndexReading reading = test::read_index(shifted[k]);
    ASSERT_TRUE(reading.ok) << "frame " << k;
    EXPECT_EQ(reading.rounded, std::max<std::int64_t>(0, static_cast<std::int64_t>(k) - 5)) << "output frame " << k;
  }
}

// PSNR of columns [x0, x1) of two images of one size.
double psnr_of_columns(const capture::PixelBuffer& a, const capture::PixelBuffer& b, int x0, int x1) {
  double squared = 0.0;
  std::int64_t count = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = x0; x < x1; ++x)
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(a.pixel(x, y)[c]) - b.pixel(x, y)[c];
        squared += d * d;
        ++count;
      }
  return squared == 0.0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 * static_cast<double>(count) / squared);
}

// Scene frame n of a synthetic URI.
capture::PixelBuffer synthetic_frame(const std::string& uri, std::int64_t n) {
  std::string error;
  auto source = capture::make_source(uri, {}, error);
  EXPECT_TRUE(source) << error;
  EXPECT_EQ(source->open(), "");
  capture::NextResult next;
  for (std::int64_t i = 0; i <= n; ++i) next = source->next(std::chrono::seconds(5));
  return *next.frame.pixels;
}

// One line down the middle; the shards right of it (a to b runs down the
// screen: its right is the screen's left, where synth:index keeps the bits
// that flip first) show the second input, frame for frame, and its last
// frame once it has ended.
TEST(ShardsRender, TheSecondInputShowsOnOneSideFrameForFrame) {
  test::TempFolder folder("shards-input2");
  std::ofstream(folder.path() / "middle.json")
      << R"({"focus": 0, "lines": [{"keys": [{"t": 0, "a": [0.5, 0.0], "b": [0.5, 1.0]}]}]})";
  std::vector<std::string> sets = kPlain;
  sets.push_back("shards.side=right");
  sets.push_back("shards.side_stream=input2");
  const std::string input = "synth:halves?frames=12", input2 = "synth:index?frames=6";
  const auto frames = render_shards(input, (folder.path() / "middle.json").string(), sets, 12, 0, 0, input2);
  ASSERT_EQ(frames.size(), 12u);
  int told_apart = 0;  // frames whose second half differs from the frame before
  for (int k : {0, 1, 2, 3, 4, 5, 9, 11}) {
    const capture::PixelBuffer& shown = frames[static_cast<std::size_t>(k)];
    const int w = shown.width;
    EXPECT_GT(psnr_of_columns(shown, synthetic_frame(input, k), w / 2 + 2, w), 35.0) << "frame " << k << ": the input";
    const capture::PixelBuffer second = synthetic_frame(input2, std::min(k, 5));
    EXPECT_GT(psnr_of_columns(shown, second, 0, w / 2 - 2), 35.0) << "frame " << k << ": the second input";
    // Where this half of frame k differs from frame k - 1, the one before is not shown.
    if (k > 0 && k <= 5 && psnr_of_columns(second, synthetic_frame(input2, k - 1), 0, w / 2 - 2) < 30.0) {
      ++told_apart;
      EXPECT_LT(psnr_of_columns(shown, synthetic_frame(input2, k - 1), 0, w / 2 - 2), 30.0) << "frame " << k << ": not the one before";
    }
  }
  EXPECT_GE(told_apart, 3);
  // Without a second input the same side shows the input blurred.
  const auto blurred = render_shards(input, (folder.path() / "middle.json").string(), sets, 2);
  const int w = blurred[1].width;
  EXPECT_GT(psnr_of_columns(blurred[1], synthetic_frame(input, 1), w / 2 + 2, w), 35.0);
  EXPECT_LT(psnr_of_columns(blurred[1], synthetic_frame(input, 1), 0, w / 2 - 2), 35.0) << "blurred";
}

// Defaults never lag the whole picture: the shards' times centre on the
// shown frame (mean offset 0), spread either way within the default
// look-ahead, some ahead and some behind; the built-in set cuts the frame
// into at least 12 shards all along its loop.
TEST(ShardsDefaults, TimesCentreOnTheShownFrameAndTheSetCutsTwelveShardsOrMore) {
  live::ParamSet params;
  live::ShardsStyle style(1);
  style.declare(params);
  EXPECT_EQ(params.value(*params.find("shards.time_offset")), 0.0) << "the mean offset";
  const double spread = params.value(*params.find("shards.time_offset.var"));
  EXPECT_GT(spread, 0.0) << "a Cubist mix of times";
  EXPECT_LE(spread, app::SessionOptions{}.lookahead) << "ahead only within the default look-ahead";
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  EXPECT_EQ(style.needs(snapshot).lookahead, static_cast<int>(std::ceil(spread)));
  EXPECT_EQ(style.needs(snapshot).past, static_cast<int>(std::ceil(spread)));
  double sum = 0.0;
  int count = 0, ahead = 0, behind = 0;
  for (double t = 100.0; t < 1100.0; t += 37.0) {  // over two loops of the set
    live::SliceBatch batch;
    const live::SliceContext context{0, 2000, 640, 360, 640, 360};
    style.slice(t, snapshot, context, batch);
    EXPECT_GE(style.arrangement().polygons.size(), 12u) << "at t = " << t;
    for (const live::Polygon& p : batch.polygons) {
      const double offset = p.source_time - t;
      EXPECT_LE(std::abs(offset), spread + 0.5);
      sum += offset;
      ++count;
      ahead += offset > 0.5;
      behind += offset < -0.5;
    }
  }
  ASSERT_GT(count, 0);
  EXPECT_LT(std::abs(sum / count), 2.0) << "the shards' times centre on the shown frame";
  EXPECT_GT(ahead, count / 5);
  EXPECT_GT(behind, count / 5);
  // Looping: the set at t and t + its period is the same.
  const live::ShardSet set = live::ShardSet::example();
  ASSERT_GT(set.period, 0.0);
  for (std::size_t i = 0; i < set.lines.size(); ++i) {
    EXPECT_EQ(set.lines[i].at(set.local_time(30.0, 25.0)).a, set.lines[i].at(set.local_time(30.0 + set.period, 25.0)).a);
    EXPECT_NEAR(glm::length(set.lines[i].at(set.period - 1e-9).a - set.lines[i].at(0.0).a), 0.0, 1e-6) << "no jump at the loop";
  }
}

// At a shot cut every shard changes shot at once, at the cut's frame: a
// shard's time stays within the shot of the frame shown (the old shot does
// not linger, the new one does not show early).
TEST(ShardsStyle, ShardTimesStayInTheShownFramesShot) {
  live::ParamSet params;
  live::ShardsStyle style(3);
  style.declare(params);
  ASSERT_EQ(params.set_text("shards.time_offset.var=8"), "");
  live::ParamSnapshot snapshot;
  params.snapshot(snapshot);
  live::VideoCube cube(20, 10);
  constexpr std::int64_t kCut = 30;
  for (std::int64_t n = 0; n < 60; ++n) {
    auto pixels = std::make_shared<capture::PixelBuffer>();
    pixels->resize(8, 6);
    capture::Frame frame;
    frame.index = n;
    frame.width = 8;
    frame.height = 6;
    frame.pixels = pixels;
    live::CubeSlot& slot = cube.prepare(n, std::move(frame));
    slot.analysis.cut = n == kCut;
    cube.publish(n);
    style.ingest(cube, n, snapshot);
    const std::int64_t shown = n - 10;  // L = 10 frames behind the newest
    if (shown < 5) continue;
    live::SliceBatch batch;
    live::SliceContext context{cube.oldest(), cube.newest(), 8, 6, 320, 240};
    context.lookahead = 10;
    style.slice(static_cast<double>(shown), snapshot, context, batch);
    int off_shot = 0, away = 0;
    for (const live::Polygon& p : batch.polygons) {
      off_shot += (shown < kCut) != (p.source_time < kCut);
      away += p.source_time != static_cast<double>(shown);
    }
    EXPECT_EQ(off_shot, 0) << "frame " << shown << ": a shard from the other shot";
    if (shown < kCut - 10 || shown > kCut + 10) {
      EXPECT_GT(away, 0) << "frame " << shown << ": away from the cut, the mix of times";
    }
  }
}

// The default look (the built-in set at the defaults), from the committed
// street recording; as StreetLooksAsItDid.
TEST(ShardsGolden, TheDefaultSetLooksAsItDid) {
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  const capture::PixelBuffer image = render_shards(street, "", {}, 21, 320, 240).at(20);
  const std::filesystem::path reference = test::golden_folder() / "shards_default.png";
  if (test::updating_golden()) test::write_png(reference, image);
  const double db = test::psnr(image, test::read_png(reference));
  EXPECT_GE(db, 35.0) << "differs from " << reference << " (PSNR " << db << " dB)";
}

// The look, from a committed recording and shard set. Tolerance: PSNR >=
// 35 dB (edges of shards and outlines may round differently on another
// rasteriser); the same run twice is identical.
TEST(ShardsGolden, StreetLooksAsItDid) {
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  const std::string set = (test::recordings_folder() / "shards-street.json").string();
  const std::vector<std::string> sets = {"shards.side=left", "shards.time_offset.var=10", "shards.zoom.var=0.4"};
  const capture::PixelBuffer image = render_shards(street, set, sets, 21, 320, 240).at(20);
  EXPECT_EQ(render_shards(street, set, sets, 21, 320, 240).at(20).rgb, image.rgb);
  const std::filesystem::path reference = test::golden_folder() / "shards_street.png";
  if (test::updating_golden()) test::write_png(reference, image);
  const double db = test::psnr(image, test::read_png(reference));
  EXPECT_GE(db, 35.0) << "differs from " << reference << " (PSNR " << db << " dB)";
}

}  // namespace
}  // namespace cubism

// Mondrian: a fresh kd-tree's balance and aspect, jitter, cell colours
// against brute-force means, cells that change a few at a time (counted per
// frame from the style's cells), frames that move while the source moves,
// shot cuts, crossfades, a smooth sweep of the cell count, golden images.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <tuple>

#include "app/session.hpp"
#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/styles/mondrian.hpp"
#include "render/render_target.hpp"
#include "style_run.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

struct Cells : test::StyleRun<live::MondrianStyle> {
  explicit Cells(const std::string& uri, const std::vector<std::string>& sets = {}) : StyleRun(uri, sets, 10, 30) {}
};

const std::string& street() {
  static const std::string path = (test::recordings_folder() / "street-640x480.mp4").string();
  return path;
}

// The largest share of the mean importance a box is off by.
double worst_imbalance(const live::VideoCube& cube, const std::vector<live::CubeBox>& boxes, const live::CubeBox& whole,
                       double blend) {
  const double mean = cube.importance(whole, whole, blend) / static_cast<double>(boxes.size());
  double worst = 0;
  for (const live::CubeBox& box : boxes) worst = std::max(worst, std::abs(cube.importance(box, whole, blend) / mean - 1.0));
  return worst;
}

double side_ratio(const live::CubeBox& b) {
  const double w = b.x1 - b.x0, h = b.y1 - b.y0;
  return std::max(w, h) / std::min(w, h);
}

live::CubeBox frames_of(const live::VideoCube& cube, std::int64_t first, std::int64_t last) {
  const live::FrameAnalysis& a = cube.analysis(last);
  return {0, a.width, 0, a.height, first, last};
}

TEST(MondrianTree, AFreshTreesLeavesHoldEqualImportanceAndTheAspectBoundsTheirSides) {
  // synth:pan's texture at the default blend (0.7): importance everywhere,
  // smooth at the scale of a cell. (A sharp edge, like synth:ball's, can
  // put a tenth of a cell's importance in one pixel column: cuts are whole
  // pixels.)
  Cells c("synth:pan?size=320x240&frames=40");
  c.engine->step_until(30);
  live::MondrianStyle::TreeSettings settings;
  std::vector<live::CubeBox> boxes;
  const live::CubeBox whole = frames_of(c.cube(), 25, 30);
  live::MondrianStyle::partition(c.cube(), 25, 30, settings, 1, boxes);
  ASSERT_EQ(boxes.size(), 64u);
  EXPECT_LE(worst_imbalance(c.cube(), boxes, whole, 0.7), 0.10);
  // The leaves tile the frame.
  double volume = 0;
  for (const live::CubeBox& box : boxes) volume += box.volume();
  EXPECT_EQ(volume, whole.volume());

  // aspect a: no cell's sides differ by more than 4 / a.
  Cells d("synth:ball?size=320x240&frames=40");
  d.engine->step_until(30);
  for (double aspect : {1.0, 0.5}) {
    settings.aspect = aspect;
    live::MondrianStyle::partition(d.cube(), 25, 30, settings, 1, boxes);
    for (const live::CubeBox& box : boxes) EXPECT_LE(side_ratio(box), 4.0 / aspect + 0.1) << "aspect " << aspect;
  }
  // Aspect 0 ignores the sides: x, then y, wherever the importance balances.
  settings.aspect = 0;
  settings.cells = 4;
  live::MondrianStyle::partition(d.cube(), 25, 30, settings, 1, boxes);
  ASSERT_EQ(boxes.size(), 4u);
  EXPECT_EQ(boxes[0].x1, boxes[1].x1) << "the root cuts x";
  EXPECT_EQ(boxes[0].y1, boxes[1].y0) << "its children cut y";
}

TEST(MondrianTree, JitterMovesTheUpperCutsAndKeepsLeavesBalanced) {
  Cells c("synth:pan?size=320x240&frames=30");
  c.engine->step_until(20);
  live::MondrianStyle::TreeSettings settings;
  std::vector<live::CubeBox> plain, jittered;
  live::MondrianStyle::partition(c.cube(), 15, 20, settings, 1, plain);
  settings.jitter = 1;
  live::MondrianStyle::partition(c.cube(), 15, 20, settings, 1, jittered);
  ASSERT_EQ(jittered.size(), 64u);
  std::set<int> plain_edges, jittered_edges;
  for (const live::CubeBox& b : plain) plain_edges.insert(b.x0);
  for (const live::CubeBox& b : jittered) jittered_edges.insert(b.x0);
  EXPECT_NE(plain_edges, jittered_edges);
  EXPECT_LE(worst_imbalance(c.cube(), jittered, frames_of(c.cube(), 15, 20), 0.7), 0.10);
}

TEST(MondrianCells, ColoursAreTheMeanOverTheCellsLifeAndItsRectangleNow) {
  // At 320x240 with 240 analysis rows the analysis colour is the frame itself.
  Cells c("synth:ball?size=320x240&frames=40", {"analysis.height=240"});
  c.engine->step_until(30);
  const std::int64_t f = 28;
  const std::vector<live::MondrianCell> cells = c.style.cells();
  ASSERT_EQ(c.cube().analysis(f).width, 320);
  int checked = 0;
  for (std::size_t i = 0; i < cells.size(); i += 5) {
    const live::MondrianCell& cell = cells[i];
    if (cell.box.t0 > f || cell.box.t1 < f) continue;
    const live::MondrianCell::Colours& kept = cell.colours[static_cast<std::size_t>(f) % cell.colours.size()];
    ASSERT_EQ(kept.frame, f);
    glm::dvec3 sum(0), now(0);
    for (std::int64_t n = cell.box.t0; n <= f; ++n) {
      const capture::Frame frame = c.cube().frame(n);
      ASSERT_TRUE(frame.pixels) << "frame " << n;
      for (int y = cell.box.y0; y < cell.box.y1; ++y)
        for (int x = cell.box.x0; x < cell.box.x1; ++x) {
          const std::uint8_t* p = frame.pixels->pixel(x, y);
          sum += glm::dvec3(p[0], p[1], p[2]);
          if (n == f) now += glm::dvec3(p[0], p[1], p[2]);
        }
    }
    const double area = static_cast<double>(cell.box.x1 - cell.box.x0) * (cell.box.y1 - cell.box.y0);
    const glm::dvec3 mean = sum / (area * static_cast<double>(f - cell.box.t0 + 1));
    for (int ch = 0; ch < 3; ++ch) {
      EXPECT_NEAR(kept.mean[ch], mean[ch], 0.5) << "cell " << i;
      EXPECT_NEAR(kept.now[ch], now[ch] / area, 0.5) << "cell " << i;
    }
    ++checked;
  }
  EXPECT_GE(checked, 8);
}

// Per frame, from the style's cells: how many are alive, and how many
// began or ended there.
struct Lives {
  std::map<std::int64_t, int> alive, changed;
};
Lives lives(const std::vector<live::MondrianCell>& cells, std::int64_t first, std::int64_t last) {
  Lives out;
  for (std::int64_t f = first; f <= last; ++f) {
    for (const live::MondrianCell& cell : cells) {
      out.alive[f] += cell.box.t0 <= f && f <= cell.box.t1;
      out.changed[f] += cell.box.t0 == f;
      out.changed[f] += cell.box.t1 == f - 1;
    }
  }
  return out;
}

TEST(MondrianLives, OnRealFootageCellsChangeAFewAtATimeAndLiveForDifferentTimes) {
  for (const std::vector<std::string>& sets :
       {std::vector<std::string>{}, {"mondrian.cells=200"}, {"mondrian.cells=16", "mondrian.importance_blend=1"}}) {
    Cells c(street(), sets);
    const std::int64_t last = c.engine->step_until(90);
    const std::vector<live::MondrianCell> cells = c.style.cells();
    const int wanted = sets.empty() ? 64 : sets[0] == "mondrian.cells=200" ? 200 : 16;
    // Recent cells only (older ones have given up their slots): from 40 frames back.
    const Lives l = lives(cells, last - 40, last);
    int changing_frames = 0;
    for (const auto& [f, changed] : l.changed) {
      EXPECT_LE(changed * 4, l.alive.at(f)) << "frame " << f << " of " << sets.size();
      EXPECT_GE(l.alive.at(f), wanted * 3 / 4);
      EXPECT_LE(l.alive.at(f), wanted * 5 / 4);
      changing_frames += changed > 0;
    }
    EXPECT_GE(changing_frames, 10) << "cells change on many frames, not all at one";
    std::set<std::int64_t> begun, lives_ended;
    for (const live::MondrianCell& cell : cells) {
      begun.insert(cell.box.t0);
      if (cell.box.t1 != live::MondrianCell::kOpen) lives_ended.insert(cell.box.t1 - cell.box.t0);
    }
    EXPECT_GE(begun.size(), 10u) << "cells begin at many frames";
    EXPECT_GE(lives_ended.size(), 5u) << "and live for different times";
  }
}

TEST(MondrianLives, TheSameRunGivesTheSameCells) {
  auto boxes = [] {
    Cells c(street());
    c.engine->step_until(60);
    std::vector<std::int64_t> out;
    for (const live::MondrianCell& cell : c.style.cells())
      out.insert(out.end(), {cell.box.x0, cell.box.x1, cell.box.y0, cell.box.y1, cell.box.t0, cell.box.t1});
    return out;
  };
  EXPECT_EQ(boxes(), boxes());
}

// The Mondrian style, but frame `cut_at` is a shot cut (as the analysis
// marks one), set on the cube before the style ingests it.
struct CutMondrian final : live::Style {
  live::MondrianStyle inner;
  std::int64_t cut_at = 30;
  explicit CutMondrian(std::uint64_t seed) : inner(seed) {}
  std::string_view name() const override { return inner.name(); }
  std::string_view description() const override { return inner.description(); }
  void declare(live::ParamSet& params) override { inner.declare(params); }
  live::StyleNeeds needs(const live::ParamSnapshot& params) const override { return inner.needs(params); }
  void time_controls(const live::ParamSet& params, double aspect, std::vector<live::TimeControl>& out) const override {
    inner.time_controls(params, aspect, out);
  }
  void ingest(const live::VideoCube& cube, std::int64_t n, const live::ParamSnapshot& params) override {
    if (n == cut_at) const_cast<live::VideoCube&>(cube).slot_to_reanalyse(n).analysis.cut = true;
    inner.ingest(cube, n, params);
  }
  void restart() override { inner.restart(); }
  void slice(double t, const live::ParamSnapshot& params, const live::SliceContext& context,
             live::SliceBatch& batch) const override {
    inner.slice(t, params, context, batch);
  }
};

TEST(MondrianCut, ACutEndsEveryCellAndTheNewShotsAreWholeFromItsFirstFrame) {
  test::StyleRun<CutMondrian> run(street(), {"mondrian.line_width=0"}, 10, 30);
  run.engine->step_until(50);
  const std::int64_t cut = run.style.cut_at;
  const std::vector<live::MondrianCell> cells = run.style.inner.cells();
  int new_shot = 0;
  for (const live::MondrianCell& cell : cells) {
    if (cell.box.t0 < cut) {
      EXPECT_LT(cell.box.t1, cut) << "an old shot's cell lives on";
      EXPECT_EQ(cell.shot_end, cut) << "every old cell, ended or not, is gone at the cut";
    } else if (cell.box.t0 == cut) {
      EXPECT_TRUE(cell.hard_start);
      ++new_shot;
    }
  }
  EXPECT_EQ(new_shot, 64);
  // On screen: before the cut only the old shot's cells (fading as they
  // do); from it only the new shot's, covering the frame exactly once,
  // opaque (no crossfade across the cut).
  const live::VideoCube& cube = run.cube();
  for (double t : {cut - 1.0, cut - 0.25, cut + 0.0, cut + 0.5, cut + 1.0}) {
    live::SliceBatch batch;
    run.style.slice(t, run.snapshot, {cube.oldest(), cube.newest(), 160, 120, 160, 120, 25.0, 0.0, false, 10}, batch);
    if (t < cut) {
      std::size_t old_shot = 0;  // fading in from half a fade (2 frames) before t0, out until half a fade after t1
      for (const live::MondrianCell& cell : cells)
        old_shot += cell.box.t0 < cut && t >= cell.box.t0 - 2.0 &&
                    t < std::min(static_cast<double>(cell.box.t1) + 3.0, static_cast<double>(cut));
      EXPECT_EQ(batch.sprites.size(), old_shot) << "t = " << t;
      continue;
    }
    double area = 0;
    for (const live::Sprite& s : batch.sprites) {
      area += s.size.x * s.size.y;
      EXPECT_EQ(s.colour.a, 1.0f) << "t = " << t;
    }
    EXPECT_EQ(batch.sprites.size(), 64u) << "t = " << t;
    EXPECT_NEAR(area, 1.0, 1e-4) << "t = " << t;
  }
  // Without the cut the same frame changes a few cells, crossfading.
  test::StyleRun<live::MondrianStyle> calm(street(), {}, 10, 30);
  calm.engine->step_until(50);
  EXPECT_LE(lives(calm.style.cells(), cut, cut).changed.at(cut), 16);
}

// Every output frame of a render at 160x120.
std::vector<capture::PixelBuffer> render_all(const std::string& input, const std::vector<std::string>& sets, int frames,
                                             const std::string& controls = "") {
  app::SessionOptions o = test::street_options("mondrian", sets, frames);
  o.input = input;
  o.width = 160;
  o.height = 120;
  o.controls_file = controls;
  return test::rendered_frames(o);
}

int largest_jump(const std::vector<capture::PixelBuffer>& frames) {
  int largest = 0;
  for (std::size_t k = 1; k < frames.size(); ++k)
    for (std::size_t i = 0; i < frames[k].rgb.size(); ++i)
      largest = std::max(largest, std::abs(frames[k].rgb[i] - frames[k - 1].rgb[i]));
  return largest;
}

// Consecutive output frames that are identical, as a share.
double identical_share(const std::vector<capture::PixelBuffer>& frames) {
  int same = 0;
  for (std::size_t k = 1; k < frames.size(); ++k) same += frames[k].rgb == frames[k - 1].rgb;
  return static_cast<double>(same) / static_cast<double>(frames.size() - 1);
}

TEST(MondrianLives, FramesMoveWhileTheSourceMoves) {
  // The street moves throughout: at most a fifth of consecutive frames alike
  // (a layout held for blocks of frames had half).
  for (const char* colour : {"mean", "follow"}) {
    const std::vector<capture::PixelBuffer> frames = render_all(street(), {std::string("mondrian.colour=") + colour}, 40);
    ASSERT_EQ(frames.size(), 40u);
    EXPECT_LE(identical_share(frames), 0.2) << colour;
  }
}

TEST(MondrianFade, NoPixelJumpsMoreThanTheCrossfadeAllowsAFrame) {
  // Fade f: a pixel moves by at most 1/f of the difference of old and new a frame.
  const int faded = largest_jump(render_all(street(), {"mondrian.fade=4"}, 40));
  EXPECT_LE(faded, 255 / 4 + 2);
  // Without the fade the cells pop: the bound above is not trivially met.
  EXPECT_GT(largest_jump(render_all(street(), {"mondrian.fade=0"}, 40)), 255 / 4 + 2);
}

TEST(MondrianFade, OnAStillSceneCellsLiveOn) {
  Cells c("synth:halves?size=320x240&frames=60");
  c.engine->step_until(50);
  int alive_from_start = 0, alive = 0;
  for (const live::MondrianCell& cell : c.style.cells()) {
    if (cell.box.t1 != live::MondrianCell::kOpen) continue;
    ++alive;
    alive_from_start += cell.box.t0 == 0;
  }
  EXPECT_GE(alive_from_start * 10, alive * 6) << "most cells of the first frame still live";
}

TEST(MondrianSweep, ANewCellCountKeepsMostCutsAndCrossfades) {
  Cells c("synth:halves?size=320x240&frames=80");
  c.engine->step_until(20);
  std::set<int> before_edges;
  std::vector<live::MondrianCell> before;
  for (const live::MondrianCell& cell : c.style.cells())
    if (cell.box.t1 == live::MondrianCell::kOpen) before.push_back(cell);
  ASSERT_EQ(before.size(), 64u);
  c.set("mondrian.cells=80");
  c.engine->step_until(60);
  std::vector<live::MondrianCell> after;
  for (const live::MondrianCell& cell : c.style.cells())
    if (cell.box.t1 == live::MondrianCell::kOpen) after.push_back(cell);
  EXPECT_GE(after.size(), 72u) << "the count moves to 80";
  EXPECT_LE(after.size(), 88u);
  // Most of the old cells' edges are still edges of a new cell.
  std::set<int> x_edges;
  for (const live::MondrianCell& cell : after) x_edges.insert(cell.box.x0);
  std::size_t kept = 0;
  for (const live::MondrianCell& cell : before) kept += x_edges.count(cell.box.x0);
  EXPECT_GE(static_cast<double>(kept) / static_cast<double>(before.size()), 0.6);
  // And on screen the change fades in like any other.
  test::TempFolder folder("mondrian-sweep");
  const std::filesystem::path log = folder.path() / "controls.jsonl";
  std::ofstream(log) << R"({"t": 5.0, "source": "param", "name": "mondrian.cells", "value": 200})" << "\n";
  EXPECT_LE(largest_jump(render_all(street(), {}, 30, log.string())), 255 / 4 + 2);
}

// The look, from a committed recording: defaults, and the palette mode.
// Tolerance: PSNR >= 40 dB (cells and colours come from integer sums and
// whole pixels; only blending may round differently elsewhere); a fixed
// seed draws the same frame twice.
TEST(MondrianGolden, StreetLooksAsItDid) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> looks = {
      {"mondrian_street.png", {}}, {"mondrian_street_palette.png", {"mondrian.palette=true", "mondrian.cells=24"}}};
  for (const auto& [file, sets] : looks) {
    auto render = [&] { return test::rendered_frame(test::street_options("mondrian", sets, 21), 20); };
    const capture::PixelBuffer image = render();
    EXPECT_EQ(render().rgb, image.rgb) << file;
    const std::filesystem::path reference = test::golden_folder() / file;
    if (test::updating_golden()) test::write_png(reference, image);
    const double db = test::psnr(image, test::read_png(reference));
    EXPECT_GE(db, 40.0) << "differs from " << reference << " (PSNR " << db << " dB)";
  }
}

}  // namespace
}  // namespace cubism

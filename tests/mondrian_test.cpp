// Mondrian: the kd-tree's balance and aspect, jitter, cell colours against
// a brute-force mean, crossfades at block boundaries, stability on a still
// scene, a smooth sweep of the cell count, golden images.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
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

live::CubeBox whole_of(const live::VideoCube& cube, const live::MondrianBlock& block) {
  const live::FrameAnalysis& a = cube.analysis(block.end);
  return {0, a.width, 0, a.height, block.start, block.end};
}

// The largest share of the mean importance a leaf is off by.
double worst_imbalance(const live::VideoCube& cube, const live::MondrianBlock& block, double blend) {
  const live::CubeBox whole = whole_of(cube, block);
  const double mean = cube.importance(whole, whole, blend) / block.leaves.size();
  double worst = 0;
  for (const live::MondrianLeaf& leaf : block.leaves)
    worst = std::max(worst, std::abs(cube.importance(leaf.box, whole, blend) / mean - 1.0));
  return worst;
}

// Longest over shortest side; time counted at `time_scale`.
double side_ratio(const live::CubeBox& b, double time_scale, bool with_time) {
  std::vector<double> sides = {static_cast<double>(b.x1 - b.x0), static_cast<double>(b.y1 - b.y0)};
  if (with_time) sides.push_back(static_cast<double>(b.t1 - b.t0 + 1) * time_scale);
  return *std::max_element(sides.begin(), sides.end()) / *std::min_element(sides.begin(), sides.end());
}

TEST(MondrianTree, LeavesHoldEqualImportanceAndTheAspectBoundsTheirSides) {
  // synth:pan's texture at the default blend (0.7): importance everywhere,
  // smooth at the scale of a cell. (A sharp edge, like synth:ball's, can
  // put a tenth of a cell's importance in one pixel column: cuts are whole
  // pixels.)
  // Every block when each is cut afresh (stability 0); with stability a
  // block may keep a cut that is a little off (see MondrianFade below).
  Cells c("synth:pan?size=320x240&frames=40", {"mondrian.cells=64", "mondrian.stability=0"});
  c.engine->step_until(30);
  const std::vector<live::MondrianBlock> blocks = c.style.blocks();
  ASSERT_GE(blocks.size(), 2u);
  for (const live::MondrianBlock& block : blocks) {
    ASSERT_EQ(block.leaves.size(), 64u);
    EXPECT_LE(worst_imbalance(c.cube(), block, 0.7), 0.10) << "block at " << block.start;
  }
  // The leaves tile the block: their volumes add up to it.
  double volume = 0;
  for (const live::MondrianLeaf& leaf : blocks[0].leaves) volume += leaf.box.volume();
  EXPECT_EQ(volume, whole_of(c.cube(), blocks[0]).volume());

  // aspect a: no cell's sides differ by more than 4 / a (in space; with
  // time, unless the block itself is thinner).
  for (double aspect : {1.0, 0.5}) {
    Cells d("synth:ball?size=320x240&frames=40", {"mondrian.cells=64", "mondrian.aspect=" + std::to_string(aspect)});
    d.engine->step_until(30);
    for (const live::MondrianBlock& block : d.style.blocks()) {
      const double block_ratio = side_ratio(whole_of(d.cube(), block), 2.0, true);
      for (const live::MondrianLeaf& leaf : block.leaves) {
        EXPECT_LE(side_ratio(leaf.box, 2.0, false), 4.0 / aspect + 0.1) << "aspect " << aspect;
        EXPECT_LE(side_ratio(leaf.box, 2.0, true), std::max(4.0 / aspect, block_ratio) + 0.1) << "aspect " << aspect;
      }
    }
  }
  // Aspect 0 ignores the sides: x, y and t are cut in turn, wherever the
  // importance balances (a cut in time inside the block, at depth 2).
  Cells e("synth:ball?size=320x240&frames=40", {"mondrian.cells=64", "mondrian.aspect=0"});
  e.engine->step_until(30);
  const live::MondrianBlock cyclic = e.style.blocks()[0];
  EXPECT_EQ(cyclic.nodes[0].axis, 0);
  EXPECT_EQ(cyclic.nodes[static_cast<std::size_t>(cyclic.nodes[0].low)].axis, 1);
}

TEST(MondrianTree, JitterMovesTheUpperCutsAndKeepsLeavesBalanced) {
  Cells plain("synth:pan?size=320x240&frames=30");
  Cells jittered("synth:pan?size=320x240&frames=30", {"mondrian.jitter=1"});  // blocks()[0]: cut afresh
  plain.engine->step_until(20);
  jittered.engine->step_until(20);
  const live::MondrianBlock a = plain.style.blocks()[0], b = jittered.style.blocks()[0];
  ASSERT_EQ(b.leaves.size(), 64u);
  // The root and its children: other positions.
  int moved = 0;
  for (int node : {0, a.nodes[0].low, a.nodes[0].high})
    moved += a.nodes[static_cast<std::size_t>(node)].position != b.nodes[static_cast<std::size_t>(node)].position;
  EXPECT_GE(moved, 2);
  EXPECT_LE(worst_imbalance(jittered.cube(), b, 0.7), 0.10);
}

TEST(MondrianCells, ColoursAreTheMeanOverTheCell) {
  // At 320x240 with 240 analysis rows the analysis colour is the frame itself.
  Cells c("synth:ball?size=320x240&frames=30", {"analysis.height=240"});
  c.engine->step_until(20);
  const live::MondrianBlock block = c.style.blocks()[0];
  ASSERT_EQ(c.cube().analysis(block.end).width, 320);
  for (std::size_t i = 0; i < block.leaves.size(); i += 7) {
    const live::MondrianLeaf& leaf = block.leaves[i];
    glm::dvec3 sum(0);
    for (std::int64_t n = leaf.box.t0; n <= leaf.box.t1; ++n) {
      const capture::Frame frame = c.cube().frame(n);
      ASSERT_TRUE(frame.pixels);
      for (int y = leaf.box.y0; y < leaf.box.y1; ++y)
        for (int x = leaf.box.x0; x < leaf.box.x1; ++x) {
          const std::uint8_t* p = frame.pixels->pixel(x, y);
          sum += glm::dvec3(p[0], p[1], p[2]);
        }
    }
    const glm::dvec3 mean = sum / leaf.box.volume();
    for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(leaf.colour[ch], mean[ch], 0.5) << "leaf " << i;
  }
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

TEST(MondrianFade, NoPixelJumpsMoreThanTheCrossfadeAllowsAFrame) {
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  // Fade f: a pixel moves by at most 1/f of the difference of old and new a frame.
  const int faded = largest_jump(render_all(street, {"mondrian.fade=4"}, 40));
  EXPECT_LE(faded, 255 / 4 + 2);
  // Without the fade the cells pop: the bound above is not trivially met.
  EXPECT_GT(largest_jump(render_all(street, {"mondrian.fade=0"}, 40)), 255 / 4 + 2);
}

// The share of one block's rectangles (in space) the next block has too, over a run.
double kept_across_blocks(const std::string& uri, const std::vector<std::string>& sets) {
  Cells c(uri, sets);
  c.engine->step_until(50);
  const std::vector<live::MondrianBlock> blocks = c.style.blocks();
  EXPECT_GE(blocks.size(), 4u);
  auto rectangles = [](const live::MondrianBlock& b) {
    std::set<std::tuple<int, int, int, int>> out;
    for (const live::MondrianLeaf& leaf : b.leaves) out.insert({leaf.box.x0, leaf.box.x1, leaf.box.y0, leaf.box.y1});
    return out;
  };
  double kept = 0, total = 0;
  for (std::size_t i = 1; i < blocks.size(); ++i) {
    const auto before = rectangles(blocks[i - 1]), after = rectangles(blocks[i]);
    for (const auto& r : after) kept += static_cast<double>(before.count(r));
    total += static_cast<double>(after.size());
  }
  return kept / total;
}

TEST(MondrianFade, OnAStillSceneCellsKeepTheirRectanglesAcrossBlocks) {
  EXPECT_GE(kept_across_blocks("synth:halves?size=320x240&frames=60", {}), 0.9);
  // Where only a little moves (synth:ball's ball), stability keeps the cuts the motion does not need to move.
  const double stable = kept_across_blocks("synth:ball?size=320x240&frames=60", {"mondrian.stability=0.1"});
  const double rebuilt = kept_across_blocks("synth:ball?size=320x240&frames=60", {"mondrian.stability=0"});
  EXPECT_GT(stable, rebuilt + 0.1) << stable << " kept with stability, " << rebuilt << " without";
}

TEST(MondrianSweep, ANewCellCountKeepsMostCutsAndCrossfades) {
  Cells c("synth:halves?size=320x240&frames=60");
  c.engine->step_until(20);
  c.set("mondrian.cells=80");
  c.engine->step_until(40);
  const std::vector<live::MondrianBlock> blocks = c.style.blocks();
  const auto changed = std::find_if(blocks.begin(), blocks.end(), [](const live::MondrianBlock& b) { return b.leaves.size() == 80; });
  ASSERT_NE(changed, blocks.end());
  ASSERT_NE(changed, blocks.begin());
  const live::MondrianBlock& before = *(changed - 1);
  ASSERT_EQ(before.leaves.size(), 64u);
  // Most of the old cells' edges are still edges of a new cell.
  std::set<int> x_edges;
  for (const live::MondrianLeaf& leaf : changed->leaves) x_edges.insert(leaf.box.x0);
  std::size_t kept = 0;
  for (const live::MondrianLeaf& leaf : before.leaves) kept += x_edges.count(leaf.box.x0);
  EXPECT_GE(static_cast<double>(kept) / before.leaves.size(), 0.6);
  // And on screen the change fades in like any block boundary.
  test::TempFolder folder("mondrian-sweep");
  const std::filesystem::path log = folder.path() / "controls.jsonl";
  std::ofstream(log) << R"({"t": 5.0, "source": "param", "name": "mondrian.cells", "value": 200})" << "\n";
  EXPECT_LE(largest_jump(render_all((test::recordings_folder() / "street-640x480.mp4").string(), {}, 30, log.string())),
            255 / 4 + 2);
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

// render --alpha: where a style draws nothing (the mosaic's gaps with its
// video background off, the mondrian's lines) the files are transparent;
// what is drawn is opaque and of the colour the opaque render gives. A PNG
// folder, an FFV1 .mkv and a ProRes 4444 .mov carry it; read back as a
// compositor reads them (OpenCV's IMREAD_UNCHANGED, FFmpeg decoding to RGBA).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/session.hpp"
#include "render/output.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

// A 2x2 mosaic of the street clip at 320x240, tiles half their 160x120 cell
// and centred in it, nothing varied: each tile covers x 40..119 (+160),
// y 30..89 (+120), the rest is gap (black without --alpha).
const std::vector<std::string> kGappedMosaic = {
    "mosaic.grid_x=2",       "mosaic.grid_y=2",       "mosaic.scale=0.5",      "mosaic.scale.var=0",
    "mosaic.offset_x.var=0", "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0",
    "mosaic.time_offset.var=0", "mosaic.texture=none", "mosaic.gap_fill=black"};

struct Point {
  int x, y;
};
const Point kGaps[] = {{0, 0}, {5, 5}, {20, 60}, {160, 120}, {200, 100}, {319, 239}, {39, 30}, {120, 89}};
const Point kTiles[] = {{40, 30}, {80, 60}, {119, 89}, {240, 60}, {80, 180}, {240, 180}, {279, 209}};

// The render of frame 2 into `out` (a folder ending in / or a file).
void render_to(const std::string& style, const std::vector<std::string>& sets, const std::string& out, bool alpha) {
  app::SessionOptions o = test::street_options(style, sets, 3);
  o.out = out;
  o.alpha = alpha;
  const app::SessionResult result = app::run_render(o);
  ASSERT_EQ(result.exit_code, 0) << result.error;
}

cv::Mat read_unchanged(const std::filesystem::path& path) {
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(image.empty()) << path;
  return image;
}

// What a shell command printed (stdout), trimmed.
std::string output_of(const std::string& command) {
  std::string text;
  if (FILE* pipe = ::popen(command.c_str(), "r")) {
    char buffer[256];
    while (std::fgets(buffer, sizeof buffer, pipe)) text += buffer;
    ::pclose(pipe);
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

// Frame 2 of a video decoded to RGBA (FFmpeg), as BGRA.
cv::Mat decoded_frame(const std::filesystem::path& video, const std::filesystem::path& png) {
  const std::string command = "ffmpeg -v error -y -i '" + video.string() +
                              "' -vf 'select=eq(n\\,2)' -frames:v 1 -pix_fmt rgba '" + png.string() + "'";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return read_unchanged(png);
}

// `alpha` (BGRA) against `opaque` (BGR): transparent at the gaps, opaque on
// the tiles, each opaque pixel's colour within `tolerance` of the opaque
// render's, each transparent one black there. Partly covered pixels: counted.
void expect_mosaic_alpha(const cv::Mat& alpha, const cv::Mat& opaque, int tolerance) {
  ASSERT_EQ(alpha.channels(), 4);
  ASSERT_EQ(opaque.channels(), 3);
  ASSERT_EQ(alpha.size(), opaque.size());
  for (const Point p : kGaps) EXPECT_EQ(alpha.at<cv::Vec4b>(p.y, p.x)[3], 0) << "gap " << p.x << "," << p.y;
  for (const Point p : kTiles) EXPECT_EQ(alpha.at<cv::Vec4b>(p.y, p.x)[3], 255) << "tile " << p.x << "," << p.y;
  int transparent = 0, solid = 0, partial = 0, wrong_colour = 0, wrong_gap = 0;
  for (int y = 0; y < alpha.rows; ++y)
    for (int x = 0; x < alpha.cols; ++x) {
      const cv::Vec4b a = alpha.at<cv::Vec4b>(y, x);
      const cv::Vec3b o = opaque.at<cv::Vec3b>(y, x);
      if (a[3] == 0) {
        ++transparent;
        wrong_gap += o[0] > 1 || o[1] > 1 || o[2] > 1;  // black without --alpha
      } else if (a[3] == 255) {
        ++solid;
        for (int c = 0; c < 3; ++c)
          if (std::abs(int(a[c]) - int(o[c])) > tolerance) {
            ++wrong_colour;
            break;
          }
      } else {
        ++partial;
      }
    }
  // Four tiles of 80x60 opaque, the rest transparent, no edge pixel between.
  EXPECT_EQ(solid, 4 * 80 * 60);
  EXPECT_EQ(transparent, 320 * 240 - 4 * 80 * 60);
  EXPECT_EQ(partial, 0);
  EXPECT_EQ(wrong_colour, 0) << "opaque pixels more than " << tolerance << " off the opaque render";
  EXPECT_EQ(wrong_gap, 0) << "transparent pixels not black in the opaque render";
}

class Alpha : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new test::TempFolder("alpha");
    render_to("mosaic", kGappedMosaic, (folder_->path() / "opaque").string() + "/", false);
  }
  static void TearDownTestSuite() {
    delete folder_;
    folder_ = nullptr;
  }
  static std::filesystem::path path(const std::string& name) { return folder_->path() / name; }
  static cv::Mat opaque() { return read_unchanged(path("opaque") / "frame_00002.png"); }
  static test::TempFolder* folder_;
};
test::TempFolder* Alpha::folder_ = nullptr;

TEST_F(Alpha, WithoutAlphaThePngsAreOpaqueRgb) {
  const cv::Mat image = opaque();
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.channels(), 3);
  // The gaps are there (black), the tiles are the street.
  EXPECT_EQ(image.at<cv::Vec3b>(5, 5), cv::Vec3b(0, 0, 0));
  const cv::Vec3b tile = image.at<cv::Vec3b>(60, 80);
  EXPECT_GT(tile[0] + tile[1] + tile[2], 30);
}

TEST_F(Alpha, PngSequenceIsTransparentInTheGapsAndOpaqueOnTheTiles) {
  render_to("mosaic", kGappedMosaic, path("alpha").string() + "/", true);
  for (const char* frame : {"frame_00000.png", "frame_00001.png", "frame_00002.png"})
    EXPECT_TRUE(std::filesystem::exists(path("alpha") / frame)) << frame;
  // Opaque pixels: exactly the opaque render's colour (tolerance 0).
  expect_mosaic_alpha(read_unchanged(path("alpha") / "frame_00002.png"), opaque(), 0);
}

TEST_F(Alpha, TheVideoBackgroundLeavesNothingTransparent) {
  std::vector<std::string> sets = kGappedMosaic;
  sets.back() = "mosaic.gap_fill=video";
  render_to("mosaic", sets, path("filled").string() + "/", true);
  const cv::Mat image = read_unchanged(path("filled") / "frame_00002.png");
  ASSERT_EQ(image.channels(), 4);
  std::vector<cv::Mat> planes;
  cv::split(image, planes);
  double low = 0, high = 0;
  cv::minMaxLoc(planes[3], &low, &high);
  EXPECT_EQ(low, 255.0);
}

TEST_F(Alpha, Ffv1MkvCarriesAlphaLosslessly) {
  render_to("mosaic", kGappedMosaic, path("alpha.mkv").string(), true);
  const std::string format = output_of("ffprobe -v error -select_streams v:0 -show_entries stream=codec_name,pix_fmt "
                                       "-of csv=p=0 '" + path("alpha.mkv").string() + "'");
  EXPECT_EQ(format, "ffv1,bgra");
  expect_mosaic_alpha(decoded_frame(path("alpha.mkv"), path("mkv.png")), opaque(), 0);
}

TEST_F(Alpha, ProRes4444MovCarriesAlpha) {
  render_to("mosaic", kGappedMosaic, path("alpha.mov").string(), true);
  const std::string format = output_of("ffprobe -v error -select_streams v:0 -show_entries stream=codec_name,profile,pix_fmt "
                                       "-of csv=p=0 '" + path("alpha.mov").string() + "'");
  // Written yuva444p10le; FFmpeg's decoder reads ProRes 4444 as 12-bit.
  EXPECT_EQ(format.rfind("prores,4444,yuva444p", 0), 0u) << format;
  // 10-bit 4:4:4 YUV and back: the colour within a few levels; the alpha exact.
  expect_mosaic_alpha(decoded_frame(path("alpha.mov"), path("mov.png")), opaque(), 4);
}

TEST_F(Alpha, WithoutAlphaTheIntermediateFilesAreOpaque) {
  render_to("mosaic", kGappedMosaic, path("opaque.mkv").string(), false);
  EXPECT_EQ(output_of("ffprobe -v error -select_streams v:0 -show_entries stream=pix_fmt -of csv=p=0 '" +
                      path("opaque.mkv").string() + "'"),
            "bgr0");
  render_to("mosaic", kGappedMosaic, path("opaque.mov").string(), false);
  EXPECT_EQ(output_of("ffprobe -v error -select_streams v:0 -show_entries stream=pix_fmt -of csv=p=0 '" +
                      path("opaque.mov").string() + "'"),
            "yuv444p12le");  // written yuv444p10le; read as 12-bit
}

// `alpha` (BGRA) against `opaque` (BGR), pixel for pixel: {transparent,
// opaque, partly covered, transparent ones not `gap` in the opaque render,
// opaque ones of another colour there}.
struct Comparison {
  int transparent = 0, solid = 0, partial = 0, wrong_gap = 0, wrong_colour = 0;
};
Comparison compare(const cv::Mat& alpha, const cv::Mat& opaque, cv::Vec3b gap) {
  Comparison c;
  EXPECT_EQ(alpha.channels(), 4);
  EXPECT_EQ(opaque.channels(), 3);
  if (alpha.channels() != 4 || opaque.channels() != 3 || alpha.size() != opaque.size()) return c;
  for (int y = 0; y < alpha.rows; ++y)
    for (int x = 0; x < alpha.cols; ++x) {
      const cv::Vec4b a = alpha.at<cv::Vec4b>(y, x);
      const cv::Vec3b o = opaque.at<cv::Vec3b>(y, x);
      if (a[3] == 0) {
        ++c.transparent;
        c.wrong_gap += o != gap;
      } else if (a[3] == 255) {
        ++c.solid;
        c.wrong_colour += cv::Vec3b(a[0], a[1], a[2]) != o;
      } else {
        ++c.partial;
      }
    }
  return c;
}

// The Voronoi diamonds with a radius too small to reach every pixel
// (voronoi.auto_radius=false) leave holes between the cells: transparent
// with --alpha, black without; the cells opaque, of the same colours.
TEST_F(Alpha, VoronoiHolesAreTransparent) {
  const std::vector<std::string> sets = {"voronoi.auto_radius=false", "voronoi.radius=0.03"};
  render_to("voronoi", sets, path("voronoi_opaque").string() + "/", false);
  render_to("voronoi", sets, path("voronoi_alpha").string() + "/", true);
  const Comparison c = compare(read_unchanged(path("voronoi_alpha") / "frame_00002.png"),
                               read_unchanged(path("voronoi_opaque") / "frame_00002.png"), cv::Vec3b(0, 0, 0));
  EXPECT_GT(c.transparent, 320 * 240 / 10);  // about a third of the picture at this radius
  EXPECT_GT(c.solid, 320 * 240 / 2);
  EXPECT_EQ(c.wrong_gap, 0);
  EXPECT_EQ(c.wrong_colour, 0);
}

// Two layers through the compositor, the crossfader half way and the post
// controls moved: the gaps (the same in both layers) stay transparent, the
// tiles opaque, of the colours the opaque render gives; the brightness
// lifts the opaque render's gaps, not the transparent ones.
TEST_F(Alpha, TwoLayersAndThePostControlsKeepTheAlpha) {
  std::vector<std::string> sets = kGappedMosaic;
  for (const std::string& set : kGappedMosaic) sets.push_back("b." + set);
  sets.push_back("b.mosaic.zoom=2");  // layer b another picture
  sets.push_back("mix.crossfade=0.5");
  sets.push_back("post.brightness=0.1");
  auto render_layers = [&](const std::string& out, bool alpha) {
    app::SessionOptions o = test::street_options("mosaic", sets, 3);
    o.style_b = "mosaic";
    o.out = out;
    o.alpha = alpha;
    const app::SessionResult result = app::run_render(o);
    ASSERT_EQ(result.exit_code, 0) << result.error;
  };
  render_layers(path("layers_opaque").string() + "/", false);
  render_layers(path("layers_alpha").string() + "/", true);
  const cv::Mat opaque = read_unchanged(path("layers_opaque") / "frame_00002.png");
  ASSERT_EQ(opaque.channels(), 3);
  const cv::Vec3b lifted = opaque.at<cv::Vec3b>(5, 5);
  EXPECT_GT(lifted[0], 20);  // the brightness is there
  const Comparison c = compare(read_unchanged(path("layers_alpha") / "frame_00002.png"), opaque, lifted);
  EXPECT_EQ(c.solid, 4 * 80 * 60);
  EXPECT_EQ(c.transparent, 320 * 240 - 4 * 80 * 60);
  EXPECT_EQ(c.wrong_gap, 0);
  EXPECT_EQ(c.wrong_colour, 0);
}

// The mondrian draws its lines (a frame around each cell) and its cells
// partition the picture: nothing is left to the background, so with
// --alpha every pixel is opaque and of the colour the opaque render gives.
TEST_F(Alpha, MondrianDrawsEverythingSoNothingIsTransparent) {
  const std::vector<std::string> sets = {"mondrian.cells=6", "mondrian.line_width=8"};
  render_to("mondrian", sets, path("mondrian_opaque").string() + "/", false);
  render_to("mondrian", sets, path("mondrian_alpha").string() + "/", true);
  const Comparison c = compare(read_unchanged(path("mondrian_alpha") / "frame_00002.png"),
                               read_unchanged(path("mondrian_opaque") / "frame_00002.png"), cv::Vec3b(20, 20, 20));
  EXPECT_EQ(c.solid, 320 * 240);
  EXPECT_EQ(c.wrong_colour, 0);
}

TEST(AlphaSinks, WhichFileOutputsCarryAlpha) {
  EXPECT_TRUE(render::file_output_takes_alpha("frames/"));
  EXPECT_TRUE(render::file_output_takes_alpha("out.mov"));
  EXPECT_TRUE(render::file_output_takes_alpha("out.mkv"));
  EXPECT_FALSE(render::file_output_takes_alpha("out.mp4"));
}

// An .mp4 asked for with --alpha: one line says it stays opaque, and the render goes on.
TEST(AlphaSinks, Mp4WithAlphaWarnsAndRendersOpaque) {
  test::TempFolder folder("alpha_mp4");
  const std::string out = (folder.path() / "out.mp4").string();
  const test::CommandResult run = test::run_cubism("render --input synth:ball?frames=3 --frames 2 --alpha --out '" + out + "'");
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("--alpha: " + out + " is H.264, which has no alpha: written opaque"), std::string::npos)
      << run.output;
  EXPECT_TRUE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace cubism

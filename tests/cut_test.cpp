// Shot cuts end the solids of the styles that grow them (issue 22): through
// an input with hard cuts, the impressionist's strokes, the Voronoi seeds
// and the Mondrian blocks of the new shot are there, fully grown, from its
// first frame, so no frame from a cut on shows the raw video: each is under
// 36 dB PSNR against its source frame (raw video, or strokes still tapering
// in, measured 38 to 44 dB).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "app/session.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

constexpr int kWidth = 320, kHeight = 240;
constexpr double kRawVideoPsnr = 36.0;

// The street's first 25 frames, the mandelbrot's first 25, then the
// street's frames 60 to 89: cuts at frames 25 and 50 (one into each clip).
constexpr std::int64_t kCuts[] = {25, 50};
constexpr int kFrames = 80;
// The stream's last frames are not checked: there the styles' solids end
// with the stream (an end, not a cut; the look-ahead's length of them).
constexpr int kEndOfStream = 10;

std::string clip_with_cuts(const test::TempFolder& folder) {
  EXPECT_EQ(std::system("ffmpeg -version >/dev/null 2>&1"), 0) << "the ffmpeg CLI is missing (make test installs it)";
  const std::filesystem::path clip = folder.path() / "cuts.mkv";
  const std::string street = (test::recordings_folder() / "street-640x480.mp4").string();
  const std::string mandelbrot = (test::recordings_folder() / "mandelbrot-640x480.mp4").string();
  const std::string command =
      "ffmpeg -nostdin -loglevel error -y -i '" + street + "' -i '" + mandelbrot +
      "' -filter_complex \"[0:v]split[s1][s2];[s1]trim=end_frame=25,setpts=PTS-STARTPTS[a];"
      "[1:v]trim=end_frame=25,setpts=PTS-STARTPTS[b];[s2]trim=start_frame=60:end_frame=90,setpts=PTS-STARTPTS[c];"
      "[a][b][c]concat=n=3:v=1[v]\" -map '[v]' -c:v ffv1 '" +
      clip.string() + "'";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return clip.string();
}

// The clip's frames at the output size.
std::vector<capture::PixelBuffer> source_frames(const std::string& clip) {
  std::vector<capture::PixelBuffer> frames;
  auto source = test::open_source(clip, false);
  if (!source) return frames;
  while (true) {
    capture::NextResult next = source->next(std::chrono::seconds(10));
    if (next.status != capture::NextStatus::frame) break;
    const capture::PixelBuffer& px = *next.frame.pixels;
    const cv::Mat rgb(px.height, px.width, CV_8UC3, const_cast<std::uint8_t*>(px.rgb.data()));
    capture::PixelBuffer& small = frames.emplace_back();
    small.resize(kWidth, kHeight);
    cv::Mat out(kHeight, kWidth, CV_8UC3, small.rgb.data());
    cv::resize(rgb, out, out.size(), 0, 0, cv::INTER_AREA);
  }
  return frames;
}

class CutTest : public ::testing::TestWithParam<const char*> {};

TEST_P(CutTest, NoFrameFromACutOnShowsTheRawVideo) {
  test::TempFolder folder("cut_test");
  const std::string clip = clip_with_cuts(folder);
  const std::vector<capture::PixelBuffer> sources = source_frames(clip);
  ASSERT_EQ(sources.size(), static_cast<std::size_t>(kFrames));
  app::SessionOptions o;
  o.input = clip;
  o.style = GetParam();
  o.width = kWidth;
  o.height = kHeight;
  o.presets_folder = "/nonexistent";
  std::vector<double> psnr;  // per output frame, against the source frame it shows
  std::vector<double> shown;
  const app::SessionResult run = app::run_render(o, [&](app::FrameReport& r) {
    const auto n = static_cast<std::size_t>(std::llround(r.t));
    if (n >= sources.size()) return;
    shown.push_back(r.t);
    psnr.push_back(test::psnr(r.target->read_back(), sources[n]));
  });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  EXPECT_EQ(run.stats.cuts, 2) << "the analysis finds both cuts";
  ASSERT_EQ(psnr.size(), static_cast<std::size_t>(kFrames));
  std::ostringstream all, raw;
  for (std::size_t k = 0; k < psnr.size(); ++k) {
    all << k << ":" << std::lround(psnr[k]) << " ";
    const bool after_a_cut = shown[k] >= static_cast<double>(kCuts[0]) && shown[k] < kFrames - kEndOfStream;
    if (after_a_cut && !(psnr[k] < kRawVideoPsnr)) raw << k << " ";
  }
  EXPECT_EQ(raw.str(), "") << GetParam() << ": these frames from a cut on look like the raw video (36 dB or more); "
                           << "dB per frame: " << all.str();
}

INSTANTIATE_TEST_SUITE_P(Styles, CutTest, ::testing::Values("impressionist", "voronoi", "mondrian"),
                         [](const ::testing::TestParamInfo<const char*>& info) { return std::string(info.param); });

}  // namespace
}  // namespace cubism

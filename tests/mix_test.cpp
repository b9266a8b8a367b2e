// Two layers and the mix: the crossfader's ends are the layers exactly, a
// style switch is a crossfade of the old and the new (which enters fully
// formed), the post controls, the freeze's release fading from the held
// picture, and every style continuous in time (odd frames of a render at
// twice the input's rate lie between their neighbours).
#include <gtest/gtest.h>

#include <chrono>

#include <cmath>
#include <fstream>

#include "app/session.hpp"
#include "live/style.hpp"
#include "render_support.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

// Mean absolute difference of two images, 0..255.
double difference(const capture::PixelBuffer& a, const capture::PixelBuffer& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(static_cast<int>(a.rgb[i]) - b.rgb[i]);
  return sum / static_cast<double>(a.rgb.size());
}

app::SessionOptions options_for(const std::string& style, const std::vector<std::string>& sets, int frames,
                                const std::string& style_b = "") {
  app::SessionOptions o = test::street_options(style, sets, frames);
  o.style_b = style_b;
  return o;
}

TEST(Mix, TheCrossfadersEndsAreTheLayersExactlyAndItsMiddleTheirBlend) {
  const capture::PixelBuffer a = test::rendered_frame(options_for("mosaic", {}, 12), 11);
  const capture::PixelBuffer b = test::rendered_frame(options_for("voronoi", {}, 12), 11);
  ASSERT_GT(difference(a, b), 5.0) << "two looks to tell apart";
  EXPECT_EQ(test::rendered_frame(options_for("mosaic", {"mix.crossfade=0"}, 12, "voronoi"), 11).rgb, a.rgb);
  EXPECT_EQ(test::rendered_frame(options_for("mosaic", {"mix.crossfade=1"}, 12, "voronoi"), 11).rgb, b.rgb);
  const capture::PixelBuffer half = test::rendered_frame(options_for("mosaic", {"mix.crossfade=0.5"}, 12, "voronoi"), 11);
  capture::PixelBuffer expected = a;
  for (std::size_t i = 0; i < expected.rgb.size(); ++i) expected.rgb[i] = static_cast<std::uint8_t>((a.rgb[i] + b.rgb[i] + 1) / 2);
  EXPECT_LT(difference(half, expected), 0.6);
  // Blends at full crossfade: multiply is a * b, difference |a - b|.
  const capture::PixelBuffer multiplied =
      test::rendered_frame(options_for("mosaic", {"mix.crossfade=1", "mix.blend=multiply"}, 12, "voronoi"), 11);
  const capture::PixelBuffer differenced =
      test::rendered_frame(options_for("mosaic", {"mix.crossfade=1", "mix.blend=difference"}, 12, "voronoi"), 11);
  capture::PixelBuffer product = a, apart = a;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    product.rgb[i] = static_cast<std::uint8_t>(std::lround(a.rgb[i] * b.rgb[i] / 255.0));
    apart.rgb[i] = static_cast<std::uint8_t>(std::abs(a.rgb[i] - b.rgb[i]));
  }
  EXPECT_LT(difference(multiplied, product), 0.6);
  EXPECT_LT(difference(differenced, apart), 0.6);
  // Layer b's controls are its own: b.voronoi.seeds changes layer b only.
  const capture::PixelBuffer fewer = test::rendered_frame(options_for("mosaic", {"mix.crossfade=1", "b.voronoi.seeds=4"}, 12, "voronoi"), 11);
  EXPECT_GT(difference(fewer, b), 1.0);
}

TEST(Mix, PostControlsAndTheMaster) {
  const capture::PixelBuffer plain = test::rendered_frame(options_for("mosaic", {}, 3), 2);
  const capture::PixelBuffer grey = test::rendered_frame(options_for("mosaic", {"post.saturation=0"}, 3), 2);
  for (int y = 0; y < grey.height; y += 7)
    for (int x = 0; x < grey.width; x += 7) {
      const std::uint8_t* p = grey.pixel(x, y);
      EXPECT_LE(std::abs(p[0] - p[1]) + std::abs(p[1] - p[2]), 2) << x << "," << y;
    }
  const capture::PixelBuffer black = test::rendered_frame(options_for("mosaic", {"mix.master=0"}, 3), 2);
  EXPECT_EQ(*std::max_element(black.rgb.begin(), black.rgb.end()), 0);
  const capture::PixelBuffer brighter = test::rendered_frame(options_for("mosaic", {"post.brightness=0.2"}, 3), 2);
  double shift = 0.0;
  int counted = 0;
  for (std::size_t i = 0; i < plain.rgb.size(); ++i)
    if (plain.rgb[i] < 190) {
      shift += brighter.rgb[i] - plain.rgb[i];
      ++counted;
    }
  EXPECT_NEAR(shift / counted, 51.0, 1.0);
}

// The look of two layers mixed, from the committed street recording.
// Tolerance: PSNR >= 38 dB (another rasteriser's rounding of the strokes);
// the same run twice is identical.
TEST(MixGolden, ImpressionistScreenedWithTimeslice) {
  const app::SessionOptions options = options_for(
      "impressionist", {"mix.crossfade=0.6", "mix.blend=screen", "post.saturation=1.3", "post.contrast=1.1"}, 21, "timeslice");
  const capture::PixelBuffer image = test::rendered_frame(options, 20);
  EXPECT_EQ(test::rendered_frame(options, 20).rgb, image.rgb);
  const std::filesystem::path reference = test::golden_folder() / "mix_street.png";
  if (test::updating_golden()) test::write_png(reference, image);
  const double db = test::psnr(image, test::read_png(reference));
  EXPECT_GE(db, 38.0) << "differs from " << reference << " (PSNR " << db << " dB)";
}

// A switch from mosaic to voronoi at t = 20 over mix.switch_time = 0.4 s
// (10 frames of the render clock's 40 ms): every frame is the old look, the
// new look, or their blend (1 - w) old + w new with w rising 0 .. 1, where
// "new" is voronoi as it shows when it has run from the start.
TEST(StyleSwitch, IsACrossfadeOfTheOldAndTheNewWhichEntersFullyFormed) {
  test::TempFolder folder("style-switch");
  const std::filesystem::path log = folder.path() / "switch.jsonl";
  std::ofstream(log) << R"({"t": 20.0, "source": "action", "action": "style", "target": "voronoi"})" << "\n";
  const auto old_look = test::rendered_frames(options_for("mosaic", {}, 36));
  const auto new_look = test::rendered_frames(options_for("voronoi", {}, 36));
  app::SessionOptions o = options_for("mosaic", {"mix.switch_time=0.4"}, 36);
  o.controls_file = log.string();
  const auto switched = test::rendered_frames(o);
  ASSERT_EQ(switched.size(), 36u);
  double previous_w = 0.0;
  for (std::size_t k = 0; k < switched.size(); ++k) {
    const capture::PixelBuffer &f = switched[k], &o0 = old_look[k], &n = new_look[k];
    if (k <= 20) {
      EXPECT_EQ(f.rgb, o0.rgb) << "frame " << k << ": the old look (the fade starts at 0 where it first shows)";
      continue;
    }
    if (k >= 30) {
      EXPECT_EQ(f.rgb, n.rgb) << "frame " << k << ": the new look";
      continue;
    }
    // The best w, by least squares, and how well (1 - w) old + w new explains the frame.
    double along = 0.0, length = 0.0;
    for (std::size_t i = 0; i < f.rgb.size(); ++i) {
      const double d = static_cast<double>(n.rgb[i]) - o0.rgb[i];
      along += (static_cast<double>(f.rgb[i]) - o0.rgb[i]) * d;
      length += d * d;
    }
    const double w = along / length;
    double residual = 0.0;
    for (std::size_t i = 0; i < f.rgb.size(); ++i)
      residual += std::abs(f.rgb[i] - ((1.0 - w) * o0.rgb[i] + w * n.rgb[i]));
    residual /= static_cast<double>(f.rgb.size());
    EXPECT_LT(residual, 0.6) << "frame " << k << ": not a blend of old and new";
    EXPECT_NEAR(w, (static_cast<double>(k) - 20.0) / 10.0, 0.02) << "frame " << k;
    EXPECT_GT(w, previous_w) << "frame " << k;
    previous_w = w;
  }
  // A cut (switch time 0): the first frame of the new style is what it shows having run all along.
  o.sets = {"mix.switch_time=0"};
  const auto cut = test::rendered_frames(o);
  EXPECT_EQ(cut[19].rgb, old_look[19].rgb);
  EXPECT_EQ(cut[20].rgb, new_look[20].rgb) << "the incoming style entered fully formed";
}

// The render clock runs at the input's rate: at 50 fps a 0.4 s switch
// spans 20 frames, half-way at frame 30 of a switch at t = 20.
TEST(StyleSwitch, ItsSecondsAreTheInputsSecondsWhateverItsRate) {
  test::TempFolder folder("style-switch-50");
  const std::filesystem::path log = folder.path() / "switch.jsonl";
  std::ofstream(log) << R"({"t": 20.0, "source": "action", "action": "style", "target": "voronoi"})" << "\n";
  auto at_50 = [](const std::string& style, std::vector<std::string> sets) {
    app::SessionOptions o = options_for(style, std::move(sets), 42);
    o.input = "synth:pan?size=320x240&fps=50";
    return o;
  };
  const auto old_look = test::rendered_frames(at_50("mosaic", {}));
  const auto new_look = test::rendered_frames(at_50("voronoi", {}));
  app::SessionOptions o = at_50("mosaic", {"mix.switch_time=0.4"});
  o.controls_file = log.string();
  const auto switched = test::rendered_frames(o);
  ASSERT_EQ(switched.size(), 42u);
  auto weight_of_new = [&](std::size_t k) {
    double along = 0.0, length = 0.0;
    for (std::size_t i = 0; i < switched[k].rgb.size(); ++i) {
      const double d = static_cast<double>(new_look[k].rgb[i]) - old_look[k].rgb[i];
      along += (static_cast<double>(switched[k].rgb[i]) - old_look[k].rgb[i]) * d;
      length += d * d;
    }
    return along / length;
  };
  EXPECT_NEAR(weight_of_new(25), 0.25, 0.03);
  EXPECT_NEAR(weight_of_new(30), 0.5, 0.03);
  EXPECT_EQ(switched[41].rgb, new_look[41].rgb);
}

// A switch asked for during a fade waits for it, then happens, even when
// the input has ended and no more frames come to carry it out.
TEST(StyleSwitch, ASwitchAskedForDuringAFadeFollowsItAtTheEndOfTheInput) {
  test::TempFolder folder("switch-in-fade");
  const std::filesystem::path log = folder.path() / "two.jsonl";
  std::ofstream(log) << R"({"t": 20.0, "source": "action", "action": "style", "target": "voronoi"})" << "\n"
                     << R"({"t": 22.0, "source": "action", "action": "style", "target": "mondrian"})" << "\n";
  app::SessionOptions o = options_for("mosaic", {"mix.switch_time=0.4"}, 36);
  o.input = "synth:pan?frames=36";  // the last ingest is at t = 26, before the first fade ends at 30
  o.controls_file = log.string();
  const auto frames = test::rendered_frames(o);
  ASSERT_EQ(frames.size(), 36u);
  app::SessionOptions alone = options_for("voronoi", {}, 36);
  alone.input = o.input;
  const auto voronoi = test::rendered_frames(alone);
  EXPECT_EQ(frames[30].rgb, voronoi[30].rgb) << "the first fade is over";
  EXPECT_GT(difference(frames[35], voronoi[35]), 1.0) << "and the second switch has begun";
}

// Layer b switches on its own: an OSC /cubism/b/style at t = 5 (replayed
// from a control log) turns layer b from mosaic to voronoi; layer a stays.
TEST(StyleSwitch, LayerBSwitchesByOscAndLayerAStays) {
  test::TempFolder folder("layer-b-switch");
  const std::filesystem::path log = folder.path() / "b.jsonl";
  std::ofstream(log) << R"({"t": 5.0, "source": "osc", "address": "/cubism/b/style", "args": ["voronoi"]})" << "\n";
  app::SessionOptions o = options_for("mosaic", {"mix.crossfade=1", "mix.switch_time=0"}, 10, "mosaic");
  o.controls_file = log.string();
  const auto frames = test::rendered_frames(o);
  ASSERT_EQ(frames.size(), 10u);
  const auto mosaic = test::rendered_frames(options_for("mosaic", {}, 10));
  const auto voronoi = test::rendered_frames(options_for("voronoi", {}, 10));
  EXPECT_EQ(frames[4].rgb, mosaic[4].rgb);
  EXPECT_EQ(frames[8].rgb, voronoi[8].rgb);
  o.sets = {"mix.crossfade=0", "mix.switch_time=0"};
  EXPECT_EQ(test::rendered_frames(o)[8].rgb, mosaic[8].rgb) << "layer a kept its style";
}

// Live: freeze at frame 10, release at 35. With post.freeze_release = 0
// the next frame is live time at once; with 10 s it still shows, nearly
// whole, the picture the freeze held, while the time underneath is live.
TEST(FreezeRelease, FadesFromTheHeldPictureBackToLiveTime) {
  for (const double release : {0.0, 10.0}) {
    app::SessionOptions o;
    o.input = "synth:index?fps=25";
    o.sets = {"mosaic.grid_x=1", "mosaic.grid_y=1", "mosaic.scale=1", "mosaic.scale.var=0", "mosaic.offset_x.var=0",
              "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0", "mosaic.time_offset.var=0",
              "mosaic.texture=none", "post.freeze_release=" + std::to_string(release)};
    o.window = false;
    o.frames = 40;
    o.presets_folder = "/nonexistent";
    std::vector<capture::PixelBuffer> images;
    std::vector<double> times;
    std::vector<std::chrono::steady_clock::time_point> presented;  // after each frame's slice and draw
    const app::SessionResult result = app::run_live(o, [&](app::FrameReport& r) {
      presented.push_back(std::chrono::steady_clock::now());
      images.push_back(r.target->read_back());
      times.push_back(r.t);
      if (r.k == 10) r.freeze = true;
      if (r.k == 35) r.freeze = false;
    });
    ASSERT_EQ(result.exit_code, 0) << result.error;
    ASSERT_EQ(images.size(), 40u);
    const capture::PixelBuffer& held = images[35];
    EXPECT_EQ(times[35], times[11]) << "frozen";
    EXPECT_GT(times[36] - times[35], 10.0) << "live time again";
    const capture::IndexReading reading = test::read_index(images[36]);
    if (release == 0.0) {
      ASSERT_TRUE(reading.ok);
      EXPECT_NEAR(reading.time, times[36], 0.05) << "the live picture at once";
      EXPECT_GT(difference(images[36], held), 5.0);
    } else {
      // The fade is by the wall clock: frame k is at most (its time - frame 35's) / 10 s of
      // the way to the live picture, and a mean difference is at most 255 (on a busy
      // machine the frames are further apart, and the fade further on).
      for (int k = 36; k < 39; ++k) {
        const double faded = std::chrono::duration<double>(presented[static_cast<std::size_t>(k)] - presented[35]).count() / release;
        EXPECT_LT(difference(images[static_cast<std::size_t>(k)], held), 1.5 + 255.0 * faded) << "frame " << k;
      }
      EXPECT_GT(difference(images[39], held), 0.0) << "fading";
    }
  }
}

// Every style at 60 fps over a 30 fps input: output frame 2j + 1 shows the
// instant between input frames j and j + 1, so where its neighbours differ
// it differs from both and is nearer each of them than they are to each
// other, and where they are the same it is too.
TEST(ContinuousTime, EveryStyleShowsTheInstantsBetweenInputFrames) {
  for (const live::StyleEntry& entry : live::style_catalog()) {
    app::SessionOptions o = test::street_options(std::string(entry.name), {}, 41);
    o.input = "synth:pan?fps=30&frames=30";
    o.fps = 60.0;
    const auto frames = test::rendered_frames(o);
    ASSERT_EQ(frames.size(), 41u) << entry.name;
    int moving = 0;
    for (std::size_t k = 21; k + 1 < frames.size(); k += 2) {
      const double before = difference(frames[k], frames[k - 1]), after = difference(frames[k], frames[k + 1]);
      const double apart = difference(frames[k - 1], frames[k + 1]);
      if (apart == 0.0) {  // a still moment of the look (a Mondrian cell keeps its colour for a block): no flicker
        EXPECT_EQ(before, 0.0) << entry.name << " frame " << k;
        continue;
      }
      ++moving;
      EXPECT_TRUE(before > 0.0 && after > 0.0 && before < apart && after < apart)
          << entry.name << " frame " << k << ": " << before << " from the one before, " << after
          << " from the one after, which are " << apart << " apart";
    }
    EXPECT_GE(moving, 3) << entry.name << ": too few moving moments to tell";
  }
}

}  // namespace
}  // namespace cubism

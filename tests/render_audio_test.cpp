// Sound offline and recorded: `render --audio FILE` analyses a sound at the
// render clock for the audio bindings (`render --bindings`), and `live
// --record-audio FILE.wav` writes what the audio input analysed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "audio/audio_file.hpp"
#include "audio/audio_input.hpp"
#include "audio/wav_recorder.hpp"
#include "render/render_target.hpp"
#include "audio_signals.hpp"
#include "jack_server.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using test::kRate;
constexpr double kFps = 25.0;
constexpr int kHop = audio::AudioAnalysis::kHop;

// ---- the 120 BPM kick track (tests/audio_signals.hpp), `seconds` long (a whole number of half seconds) ----

std::vector<double> kick_times(double seconds = 12.0) { return test::kick_times(static_cast<int>(seconds * 2)); }
std::vector<float> kick_track(double seconds = 12.0) { return test::kick_track(false, static_cast<int>(seconds * 2)); }

std::filesystem::path write_kick_wav(const std::filesystem::path& folder, double seconds = 12.0) {
  const auto path = folder / "kick.wav";
  EXPECT_EQ(audio::write_wav16(path, kick_track(seconds), kRate), "");
  return path;
}

std::filesystem::path write_zoom_bindings(const std::filesystem::path& folder) {
  const auto path = folder / "b.toml";
  std::ofstream(path) << "[[binding]]\naudio = \"low\"\nparam = \"mosaic.zoom\"\n";
  return path;
}

// The render the tests share: the ball at 25 fps, mosaic, 160x120.
app::SessionOptions mosaic_render(int frames) {
  app::SessionOptions o;
  o.input = "synth:ball?size=160x120&fps=25&frames=400";
  o.style = "mosaic";
  o.frames = frames;
  o.presets_folder = "/nonexistent";
  return o;
}

struct Rendered {
  app::SessionResult result;
  std::vector<capture::PixelBuffer> frames;
  std::vector<double> zoom;  // mosaic.zoom as each frame was sliced
};

Rendered render(const app::SessionOptions& o) {
  Rendered out;
  app::Controls* controls = nullptr;
  out.result = app::run_render(
      o,
      [&](app::FrameReport& r) {
        out.frames.push_back(r.target->read_back());
        const live::ParamSet& params = controls->params();
        out.zoom.push_back(params.value(*params.find("mosaic.zoom")));
      },
      [&](app::Controls& c) { controls = &c; });
  return out;
}

// ---- render --audio ---------------------------------------------------------------

TEST(RenderAudio, TheZoomFollowsTheBassAndTwoRendersAreEqualFrameForFrame) {
  test::TempFolder dir("render-audio");
  app::SessionOptions o = mosaic_render(100);  // 4 s: 8 kicks
  o.audio_file = write_kick_wav(dir.path()).string();
  o.bindings_file = write_zoom_bindings(dir.path()).string();
  o.stats_file = (dir.path() / "stats.json").string();
  const Rendered first = render(o);
  ASSERT_EQ(first.result.exit_code, 0) << first.result.error;
  ASSERT_EQ(first.frames.size(), 100u);
  const Rendered second = render(o);
  ASSERT_EQ(second.result.exit_code, 0) << second.result.error;
  ASSERT_EQ(second.frames.size(), first.frames.size());
  for (std::size_t k = 0; k < first.frames.size(); ++k) {
    ASSERT_EQ(first.frames[k].rgb, second.frames[k].rgb) << "frame " << k;
    ASSERT_EQ(first.zoom[k], second.zoom[k]) << "frame " << k;
  }

  // At each kick (frame 6.25 + 12.5 n, the analysis a block or two behind)
  // the zoom rises; between kicks (a quarter second on) it is back down.
  const std::vector<double> kicks = kick_times(4.0);
  for (std::size_t n = 0; n < kicks.size(); ++n) {
    const auto kick = static_cast<std::size_t>(std::ceil(kicks[n] * kFps));
    double high = 0.0, low = 1e9;
    for (std::size_t k = kick; k <= kick + 2 && k < first.zoom.size(); ++k) high = std::max(high, first.zoom[k]);
    for (std::size_t k = kick + 5; k <= kick + 9 && k < first.zoom.size(); ++k) low = std::min(low, first.zoom[k]);
    if (n > 0) {
      EXPECT_GT(high, first.zoom[kick - 3] + 0.5) << "kick " << n << " at frame " << kick;
    }
    EXPECT_GT(high, low + 0.5) << "kick " << n << " at frame " << kick;
  }
  // The picture follows: a kick's frame differs from the frame before it more than two quiet frames differ.
  auto difference = [](const capture::PixelBuffer& a, const capture::PixelBuffer& b) {
    double sum = 0.0;
    for (std::size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
    return sum;
  };
  const auto kick = static_cast<std::size_t>(std::ceil(kicks[3] * kFps));
  EXPECT_GT(difference(first.frames[kick], first.frames[kick - 2]),
            2.0 * difference(first.frames[kick + 7], first.frames[kick + 8]));

  // The stats' audio object, counted at the render clock: every block ending by the last frame's time.
  std::ifstream stats_file(o.stats_file);
  const nlohmann::json stats = nlohmann::json::parse(stats_file);
  ASSERT_TRUE(stats.contains("audio")) << stats.dump();
  const double last_s = 99.0 / kFps;
  EXPECT_EQ(stats["audio"]["blocks"].get<std::uint64_t>(), static_cast<std::uint64_t>(std::floor(last_s * kRate / kHop)));
  EXPECT_NEAR(stats["audio"]["onsets"].get<double>(), 8.0, 1.0);
  EXPECT_GE(stats["audio"]["beats"].get<double>(), 1.0);
  EXPECT_TRUE(stats["audio"].contains("bpm"));
}

TEST(RenderAudio, TheStatsCountTheSoundAtTheRenderClock) {
  test::TempFolder dir("render-audio-stats");
  app::SessionOptions o = mosaic_render(100);
  o.audio_file = write_kick_wav(dir.path()).string();
  o.stats_file = (dir.path() / "stats.json").string();
  const Rendered run = render(o);
  ASSERT_EQ(run.result.exit_code, 0) << run.result.error;
  std::ifstream stats_file(o.stats_file);
  const nlohmann::json stats = nlohmann::json::parse(stats_file);
  ASSERT_TRUE(stats.contains("audio")) << stats.dump();
  // Every block ending by the last frame's time (frame 99: 3.96 s), and the onsets of the kicks before it.
  EXPECT_EQ(stats["audio"]["blocks"].get<std::uint64_t>(), static_cast<std::uint64_t>(std::floor(99.0 / kFps * kRate / kHop)));
  EXPECT_NEAR(stats["audio"]["onsets"].get<double>(), 8.0, 1.0);
  EXPECT_GE(stats["audio"]["beats"].get<double>(), 1.0);
  EXPECT_GE(stats["audio"]["bpm"].get<double>(), 0.0);
  // Without --audio there is no audio object.
  o.audio_file.clear();
  ASSERT_EQ(render(o).result.exit_code, 0);
  std::ifstream again(o.stats_file);
  EXPECT_FALSE(nlohmann::json::parse(again).contains("audio"));
}

TEST(RenderAudio, ABankHearsTheSoundAtInputZerosClock) {
  test::TempFolder dir("render-audio-bank");
  app::SessionOptions o = mosaic_render(50);
  o.more_inputs = {"synth:index?size=160x120&fps=25&frames=400"};
  o.audio_file = write_kick_wav(dir.path(), 2.0).string();
  o.bindings_file = write_zoom_bindings(dir.path()).string();
  const Rendered run = render(o);
  ASSERT_EQ(run.result.exit_code, 0) << run.result.error;
  ASSERT_EQ(run.zoom.size(), 50u);
  ASSERT_TRUE(run.result.stats.audio);
  EXPECT_EQ(run.result.stats.audio->blocks, static_cast<std::uint64_t>(std::floor(49.0 / kFps * kRate / kHop)));
  // Input 0's zoom rises at the kicks, as a single scene's does.
  const Rendered single = [&] {
    app::SessionOptions one = o;
    one.more_inputs.clear();
    return render(one);
  }();
  ASSERT_EQ(single.zoom.size(), run.zoom.size());
  for (std::size_t k = 0; k < run.zoom.size(); ++k) EXPECT_EQ(run.zoom[k], single.zoom[k]) << "frame " << k;
  EXPECT_GT(*std::max_element(run.zoom.begin(), run.zoom.end()), 2.0);
}

TEST(RenderAudio, PastTheSoundsEndTheBlocksAreSilence) {
  test::TempFolder dir("render-audio-end");
  app::SessionOptions o = mosaic_render(75);  // 3 s of video, 1 s of sound
  o.audio_file = write_kick_wav(dir.path(), 1.0).string();
  o.bindings_file = write_zoom_bindings(dir.path()).string();
  const Rendered run = render(o);
  ASSERT_EQ(run.result.exit_code, 0) << run.result.error;
  ASSERT_TRUE(run.result.stats.audio);
  EXPECT_EQ(run.result.stats.audio->blocks, static_cast<std::uint64_t>(std::floor(74.0 / kFps * kRate / kHop)));
  EXPECT_NEAR(static_cast<double>(run.result.stats.audio->onsets), 2.0, 1.0) << "the kicks of the one second";
  // After the sound (its last kick at 0.75 s): the bass's release only falls, to the bottom of the zoom's range.
  for (std::size_t k = 26; k < run.zoom.size(); ++k) EXPECT_LE(run.zoom[k], run.zoom[k - 1]) << "frame " << k;
  EXPECT_GT(run.zoom[20], 1.0) << "a kick at 0.75 s";
  EXPECT_LT(run.zoom.back(), 0.26);
}

TEST(RenderAudio, GivenALogAndTheSoundTheLogWinsForWhatItHolds) {
  test::TempFolder dir("render-audio-log-wins");
  app::SessionOptions o = mosaic_render(100);
  o.audio_file = write_kick_wav(dir.path()).string();
  const auto bindings = dir.path() / "b.toml";
  std::ofstream(bindings) << "[[binding]]\naudio = \"low\"\nparam = \"mosaic.zoom\"\n"
                             "[[binding]]\naudio = \"low\"\nparam = \"mosaic.rotation\"\n"
                             "[[binding]]\naudio = \"beat\"\naction = \"style\"\n";
  o.bindings_file = bindings.string();
  // What live logged of the bass on the zoom, and of the beat on the style: the log holds those two.
  const auto log = dir.path() / "controls.jsonl";
  std::ofstream(log) << "{\"t\": 20, \"source\": \"param\", \"name\": \"mosaic.zoom\", \"value\": 2.0, \"cause\": \"audio.low\"}\n"
                        "{\"t\": 60, \"source\": \"param\", \"name\": \"mosaic.zoom\", \"value\": 3.0, \"cause\": \"audio.low\"}\n"
                        "{\"t\": 80, \"source\": \"action\", \"action\": \"style\", \"target\": \"voronoi\", \"cause\": \"audio.beat\"}\n";
  o.controls_file = log.string();
  app::Controls* controls = nullptr;
  std::vector<double> zoom, rotation;
  const app::SessionResult run = app::run_render(
      o,
      [&](app::FrameReport&) {
        const live::ParamSet& params = controls->params();
        zoom.push_back(params.value(*params.find("mosaic.zoom")));
        rotation.push_back(params.value(*params.find("mosaic.rotation")));
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(run.exit_code, 0) << run.error;
  ASSERT_EQ(zoom.size(), 100u);
  // The zoom is the log's alone: its default, then 2, then 3, whatever the kicks do.
  for (std::size_t k = 0; k < zoom.size(); ++k)
    ASSERT_EQ(zoom[k], k < 20 ? 1.0 : k < 60 ? 2.0 : 3.0) << "frame " << k;
  // The rotation the log does not hold follows the bass.
  EXPECT_GT(*std::max_element(rotation.begin(), rotation.end()) - *std::min_element(rotation.begin(), rotation.end()), 10.0);
  // The beat's style switches are the log's one, not one a beat.
  EXPECT_EQ(run.stats.switches, 1);
}

TEST(RenderAudio, TheCommandRendersTheSameFilesTwiceAndRefusesASoundlessFile) {
  test::TempFolder dir("render-audio-cli");
  const std::string kick = write_kick_wav(dir.path(), 2.0).string();
  const std::string bindings = write_zoom_bindings(dir.path()).string();
  const std::string common = "render -q --input 'synth:ball?size=96x72&fps=25&frames=100' --style mosaic --frames 30 "
                             "--audio " + kick + " --bindings " + bindings + " --out ";
  for (const char* name : {"a/", "b/"}) {
    const test::CommandResult result = test::run_cubism(common + (dir.path() / name).string());
    ASSERT_EQ(result.status, 0) << result.output;
  }
  for (int k = 0; k < 30; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", k);
    std::ifstream a(dir.path() / "a" / name, std::ios::binary), b(dir.path() / "b" / name, std::ios::binary);
    const std::string bytes_a((std::istreambuf_iterator<char>(a)), {}), bytes_b((std::istreambuf_iterator<char>(b)), {});
    ASSERT_FALSE(bytes_a.empty()) << name;
    ASSERT_EQ(bytes_a, bytes_b) << name;
  }

  // A video without sound, a file that is not sound at all, a file not there: one line naming it, status 2.
  const std::string silent_video = (test::recordings_folder() / "ball-320x240.mp4").string();
  const auto text = dir.path() / "notes.wav";
  std::ofstream(text) << "not a sound\n";
  for (const std::string& bad : {silent_video, text.string(), (dir.path() / "missing.wav").string()}) {
    const test::CommandResult result = test::run_cubism(
        "render -q --input 'synth:ball?size=64x48&frames=4' --audio " + bad + " --out " + (dir.path() / "c/").string());
    EXPECT_EQ(result.status, 2) << result.output;
    EXPECT_NE(result.output.find("--audio " + bad + ": "), std::string::npos) << result.output;
    EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
  }
}

// ---- live --record-audio ----------------------------------------------------------

TEST(RecordAudio, WhatTheInputAnalysedIsInTheFileSampleForSample) {
  test::TempFolder dir("record-audio");
  const auto wav = dir.path() / "sound.wav";
  const std::vector<float> track = kick_track(3.0);
  const std::size_t fed = track.size() - 300;  // not a whole number of blocks: the last part-block is kept too
  audio::AudioInputOptions options;
  options.record_path = wav;
  audio::AudioInput input(options);
  ASSERT_EQ(input.start_without_device(kRate), "");
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "sound.wav.partial.wav"));
  audio::AudioFeatures block;
  std::size_t blocks = 0;
  for (std::size_t at = 0; at < fed;) {  // callbacks of odd sizes, as a device's, drained as the frame loop does
    const auto frames = static_cast<unsigned>(std::min<std::size_t>(fed - at, 333));
    input.on_samples(track.data() + at, frames, 1);
    at += frames;
    while (input.pop(block)) ++blocks;
  }
  EXPECT_EQ(blocks, fed / kHop);
  ASSERT_EQ(input.stop(), "");
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "sound.wav.partial.wav"));
  EXPECT_EQ(input.recorded_samples(), fed);
  EXPECT_EQ(input.record_dropped(), 0u);

  std::string error;
  const audio::AudioClip clip = audio::read_audio_file(wav, error);
  ASSERT_EQ(error, "");
  EXPECT_EQ(clip.sample_rate, kRate);
  ASSERT_EQ(clip.samples.size(), fed);
  for (std::size_t i = 0; i < fed; ++i) ASSERT_EQ(clip.samples[i], track[i]) << "sample " << i;
}

TEST(RecordAudio, StereoIsRecordedAsTheMonoItWasAnalysedAs) {
  test::TempFolder dir("record-audio-stereo");
  const auto wav = dir.path() / "stereo.wav";
  const std::vector<float> track = kick_track(1.0);
  std::vector<float> interleaved;
  for (float x : track) {
    interleaved.push_back(x);
    interleaved.push_back(-0.5f * x);
  }
  audio::AudioInputOptions options;
  options.record_path = wav;
  audio::AudioInput input(options);
  ASSERT_EQ(input.start_without_device(kRate), "");
  input.on_samples(interleaved.data(), static_cast<unsigned>(track.size()), 2);
  ASSERT_EQ(input.stop(), "");
  std::string error;
  const audio::AudioClip clip = audio::read_audio_file(wav, error);
  ASSERT_EQ(error, "");
  ASSERT_EQ(clip.samples.size(), track.size());
  for (std::size_t i = 0; i < track.size(); ++i)
    ASSERT_EQ(clip.samples[i], (track[i] + -0.5f * track[i]) * 0.5f) << "sample " << i;
}

TEST(RecordAudio, AFullRingDropsBlocksAndTheFileGetsSilenceInTheirPlace) {
  test::TempFolder dir("record-audio-full");
  const auto wav = dir.path() / "full.wav";
  audio::WavRecorder recorder(2);  // two blocks of room: the writer (every 20 ms) cannot keep up with a burst
  ASSERT_EQ(recorder.open(wav, kRate), "");
  constexpr int kBlocks = 2000;
  std::vector<float> block(kHop);
  for (int b = 0; b < kBlocks; ++b) {
    for (int i = 0; i < kHop; ++i) block[i] = static_cast<float>(b + 1) / kBlocks;  // never 0
    recorder.push(block.data(), kHop);
  }
  ASSERT_EQ(recorder.finish(), "");
  EXPECT_GT(recorder.dropped(), 0u);
  std::string error;
  const audio::AudioClip clip = audio::read_audio_file(wav, error);
  ASSERT_EQ(error, "");
  ASSERT_EQ(clip.samples.size(), static_cast<std::size_t>(kBlocks) * kHop) << "time stays aligned";
  std::uint64_t silent = 0;
  for (int b = 0; b < kBlocks; ++b) {
    const float first = clip.samples[static_cast<std::size_t>(b) * kHop];
    ASSERT_TRUE(first == 0.0f || first == static_cast<float>(b + 1) / kBlocks) << "block " << b;
    for (int i = 1; i < kHop; ++i) ASSERT_EQ(clip.samples[static_cast<std::size_t>(b) * kHop + i], first);
    if (first == 0.0f) silent += kHop;
  }
  EXPECT_EQ(silent, recorder.dropped());
}

TEST(RecordAudio, APartialFileAlreadyThereIsNeverWrittenOver) {
  test::TempFolder dir("record-audio-partial");
  const auto wav = dir.path() / "show.wav";
  std::ofstream(dir.path() / "show.wav.partial.wav") << "someone else's";
  audio::WavRecorder recorder;
  const std::string error = recorder.open(wav, kRate);
  EXPECT_NE(error.find("is in the way"), std::string::npos) << error;
  std::ifstream kept(dir.path() / "show.wav.partial.wav");
  std::string text;
  std::getline(kept, text);
  EXPECT_EQ(text, "someone else's");
  EXPECT_FALSE(std::filesystem::exists(wav));
  // The input says so at start, before any device is looked for (even one it would wait for).
  audio::AudioInputOptions options;
  options.device = "jack";
  options.wait = true;
  options.record_path = wav;
  audio::AudioInput input(options);
  const std::string said = input.start();
  EXPECT_NE(said.find("--record-audio " + wav.string() + ": "), std::string::npos) << said;
  EXPECT_NE(said.find("is in the way"), std::string::npos) << said;
  // Aborted: nothing new is left.
  audio::WavRecorder other;
  ASSERT_EQ(other.open(dir.path() / "other.wav", kRate), "");
  other.abort();
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "other.wav"));
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "other.wav.partial.wav"));
}

// ---- live, then replayed ----------------------------------------------------------

// A JACK server of this binary's own (tests/jack_server.hpp; named after the pid), for the live show below.
[[maybe_unused]] ::testing::Environment* const jack_server = ::testing::AddGlobalTestEnvironment(new test::JackServer);

// `live --audio-in jack --bindings B --record-controls C --record-input I
// --record-audio A` while a JACK client plays the kick track into
// cubism-audio:audio_in; then `render --input I --controls C` equals the show frame
// for frame, and so does the same with `--audio A --bindings B` (the log wins
// for the bass on the zoom it holds). The recorded sound holds the kicks,
// the first sample for sample.
TEST(LiveThenReplay, TheRenderOfAShowThatHeardTheKicksEqualsItFrameForFrame) {
  const char* server = std::getenv("JACK_DEFAULT_SERVER");
  ASSERT_NE(server, nullptr);
  test::TempFolder dir("live-audio-replay");
  const auto log = dir.path() / "controls.jsonl";
  const auto video = dir.path() / "input.mkv";
  const auto sound = dir.path() / "sound.wav";
  const std::string bindings = write_zoom_bindings(dir.path()).string();
  app::SessionOptions live;
  live.input = "synth:ball?size=160x120&fps=25";
  live.style = "mosaic";
  live.window = false;
  live.frames = 25 * 60;  // at most a minute: the show ends once the track is over
  live.presets_folder = "/nonexistent";
  live.osc_port = -1;
  live.oscquery_port = -1;
  live.audio_in = "jack";
  live.audio_jack_server = server;
  live.bindings_file = bindings;
  live.record_controls = log.string();
  live.record_input = video.string();
  live.record_audio = sound.string();

  const std::vector<float> track = test::kick_track(false, 8);  // 4 s
  test::Player player(track, "cubism-replay-test-player", server);
  ASSERT_TRUE(player.ok());
  app::Controls* controls = nullptr;
  bool connected = false;
  std::int64_t done_at = -1;
  std::vector<capture::PixelBuffer> presented;
  std::vector<double> zoom;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.push_back(r.target->read_back());
        const live::ParamSet& params = controls->params();
        zoom.push_back(params.value(*params.find("mosaic.zoom")));
        if (!connected) {
          connected = player.connect("cubism-audio:audio_in");
          if (connected) player.play();
          else if (r.k > 250) r.quit = true;  // never there: the assertion below says so
        }
        if (player.done() && done_at < 0) done_at = r.k;
        if (done_at >= 0 && r.k >= done_at + 12) r.quit = true;
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_TRUE(connected) << "cubism-audio:audio_in was not there to connect to";
  ASSERT_TRUE(result.stats.audio.has_value());
  EXPECT_NEAR(static_cast<double>(result.stats.audio->onsets), 8.0, 1.0);
  EXPECT_GT(*std::max_element(zoom.begin(), zoom.end()) - *std::min_element(zoom.begin(), zoom.end()), 1.0)
      << "the bass moved the zoom live";
  EXPECT_EQ(result.stats.recording_dropped, 0);

  app::SessionOptions o;
  o.input = video.string();
  o.style = "mosaic";
  o.controls_file = log.string();
  o.presets_folder = "/nonexistent";
  for (const bool with_sound : {false, true}) {
    if (with_sound) {
      o.audio_file = sound.string();
      o.bindings_file = bindings;
    }
    std::vector<capture::PixelBuffer> rendered;
    const app::SessionResult replay =
        app::run_render(o, [&](app::FrameReport& r) { rendered.push_back(r.target->read_back()); });
    ASSERT_EQ(replay.exit_code, 0) << replay.error;
    ASSERT_EQ(rendered.size(), presented.size()) << (with_sound ? "with --audio" : "the log alone");
    for (std::size_t k = 0; k < rendered.size(); ++k)
      ASSERT_TRUE(rendered[k].rgb == presented[k].rgb) << "frame " << k << (with_sound ? " with --audio" : "");
  }

  // The sound recorded: the first kick's samples exactly, after the silence before the track began (later a
  // JACK cycle the loaded machine skipped for the input may be missing, from the analysis and the file alike),
  // and the track's kicks when the file is analysed again.
  std::string error;
  const audio::AudioClip clip = audio::read_audio_file(sound, error);
  ASSERT_EQ(error, "");
  EXPECT_EQ(clip.sample_rate, kRate);
  const auto first_sound = [](const std::vector<float>& s) {
    return static_cast<std::size_t>(std::find_if(s.begin(), s.end(), [](float x) { return x != 0.0f; }) - s.begin());
  };
  const std::size_t heard = first_sound(clip.samples), played = first_sound(track);
  ASSERT_LT(heard + kRate * 60 / 1000, clip.samples.size());
  for (std::size_t i = 0; i < kRate * 60 / 1000; ++i)
    ASSERT_EQ(clip.samples[heard + i], track[played + i]) << "sample " << i << " of the first kick";
  audio::AudioAnalysis again;
  std::uint64_t onsets = 0;
  for (std::size_t at = 0; at + kHop <= clip.samples.size(); at += kHop) onsets = again.process(clip.samples.data() + at).onsets;
  EXPECT_NEAR(static_cast<double>(onsets), 8.0, 1.0);
  EXPECT_GE(onsets, result.stats.audio->onsets) << "the file holds at least what the frame loop took";
}

}  // namespace
}  // namespace cubism

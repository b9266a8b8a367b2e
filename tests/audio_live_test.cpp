// Sound into `cubism live`: the tempo clock following the sound's tempo and
// beats (controllers::AudioTempo, `--tempo audio`), given made-up blocks and
// the kick track's analysis; and `live --audio-in jack --tempo audio` end to
// end through a real JACK server of this binary's own (tests/jack_server.sh,
// named after the pid: no other test's client meets its `cubism-audio:audio_in`),
// a JACK client playing the 120 BPM kick track into the port while the show
// runs headless; the flags' bad input.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "audio/audio_analysis.hpp"
#include "audio/audio_features.hpp"
#include "controllers/tempo.hpp"
#include "audio_signals.hpp"
#include "jack_server.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using controllers::AudioTempo;
using controllers::Tempo;
using test::kRate;
constexpr std::int64_t kHop = audio::AudioAnalysis::kHop;
constexpr std::int64_t kSecond = 1'000'000'000;

// The steady time of a sample whose block was heard with no delay, the sound starting at `start_ns`.
std::int64_t at_sample(std::int64_t start_ns, double sample) {
  return start_ns + static_cast<std::int64_t>(sample * 1e9 / kRate);
}

// Made-up blocks of a steady tempo: `bpm` with `confidence`, a beat in the
// block that holds each beat's sample (the first at `first_beat_s`).
struct SteadyBlocks {
  double bpm = 128.0;
  float confidence = 0.8f;
  double first_beat_s = 0.3;
  std::int64_t block = -1;
  audio::AudioFeatures next() {
    audio::AudioFeatures f;
    f.block = ++block;
    f.sample_rate = kRate;
    f.end_sample = (block + 1) * kHop;
    const double period = 60.0 / bpm * kRate;
    const double first = first_beat_s * kRate;
    // The latest beat at or before this block's end, if it lies in this block.
    const double n = std::floor((static_cast<double>(f.end_sample - 1) - first) / period);
    const double beat = first + n * period;
    if (n >= 0 && beat >= static_cast<double>(f.end_sample - kHop)) {
      f.beat = true;
      f.beat_sample = beat;
    }
    f.bpm = static_cast<float>(bpm);
    f.confidence = confidence;
    return f;
  }
};

TEST(AudioTempo, AConfidentTempoLeadsAndItsBeatsLandOnWholeBeats) {
  Tempo tempo;
  AudioTempo audio;
  SteadyBlocks blocks;
  const std::int64_t start = 1000 * kSecond, delay = 30'000'000;  // each block taken 30 ms after it ends, or later
  std::vector<double> counts_at_beats;
  for (int i = 0; i < 8 * kRate / kHop; ++i) {
    const audio::AudioFeatures f = blocks.next();
    // Taken late by 30 ms and, every third block, by up to 20 ms more (the frame loop's wait).
    const std::int64_t taken = at_sample(start, static_cast<double>(f.end_sample)) + delay + (i % 3) * 7'000'000;
    audio.hear(tempo, f, taken);
    if (f.beat) counts_at_beats.push_back(tempo.beats_at(at_sample(start, f.beat_sample) + delay));
  }
  EXPECT_EQ(tempo.source(), Tempo::Source::audio);
  EXPECT_EQ(Tempo::stats_name(tempo.source()), "audio");
  EXPECT_EQ(Tempo::display_name(tempo.source()), "audio");
  EXPECT_TRUE(tempo.followed());
  EXPECT_DOUBLE_EQ(tempo.bpm(), 128.0);
  ASSERT_GE(counts_at_beats.size(), 16u);
  // Each beat lands on a whole beat (the sound's clock mapped through the 30 ms the least delay says), one after the other.
  for (std::size_t i = 0; i < counts_at_beats.size(); ++i) {
    EXPECT_NEAR(counts_at_beats[i], std::round(counts_at_beats[i]), 1e-3) << "beat " << i;
    if (i > 0) {
      EXPECT_NEAR(counts_at_beats[i] - counts_at_beats[i - 1], 1.0, 1e-3) << "beat " << i;
    }
  }
  // Between beats the count runs at the tempo.
  const std::int64_t at = at_sample(start, blocks.first_beat_s * kRate) + delay;
  EXPECT_NEAR(tempo.beats_at(at + kSecond) - tempo.beats_at(at), 128.0 / 60.0, 1e-9);
}

TEST(AudioTempo, WithoutAConfidentEstimateTheClockKeepsItsTempo) {
  Tempo tempo;
  AudioTempo audio;
  const std::int64_t start = 50 * kSecond;
  tempo.tap(start - 3 * kSecond / 2);
  tempo.tap(start - kSecond);  // 120 BPM by taps
  ASSERT_EQ(tempo.source(), Tempo::Source::tap);
  SteadyBlocks unsure;
  unsure.bpm = 90.0;
  unsure.confidence = AudioTempo::kMinConfidence / 2;
  for (int i = 0; i < 2 * kRate / kHop; ++i) {
    const audio::AudioFeatures f = unsure.next();
    audio.hear(tempo, f, at_sample(start, static_cast<double>(f.end_sample)));
  }
  EXPECT_EQ(tempo.source(), Tempo::Source::tap) << "an unsure estimate leads nothing";
  EXPECT_DOUBLE_EQ(tempo.bpm(), 120.0);
  EXPECT_FALSE(audio.leading());
  // Sure of 100 BPM: it leads.
  SteadyBlocks sure;
  sure.bpm = 100.0;
  sure.block = unsure.block;
  for (int i = 0; i < 2 * kRate / kHop; ++i) {
    const audio::AudioFeatures f = sure.next();
    audio.hear(tempo, f, at_sample(start, static_cast<double>(f.end_sample)));
  }
  EXPECT_EQ(tempo.source(), Tempo::Source::audio);
  EXPECT_DOUBLE_EQ(tempo.bpm(), 100.0);
  // Silence: no estimate, no beats; the last tempo stays and the count runs on evenly.
  std::int64_t block = sure.block;
  double before = 0;
  for (int i = 0; i < 2 * kRate / kHop; ++i) {
    audio::AudioFeatures f;
    f.block = ++block;
    f.sample_rate = kRate;
    f.end_sample = (block + 1) * kHop;
    const std::int64_t taken = at_sample(start, static_cast<double>(f.end_sample));
    if (i == 0) before = tempo.beats_at(taken);
    audio.hear(tempo, f, taken);
  }
  EXPECT_DOUBLE_EQ(tempo.bpm(), 100.0);
  EXPECT_EQ(tempo.source(), Tempo::Source::audio);
  const std::int64_t end = at_sample(start, static_cast<double>((block + 1) * kHop));
  const std::int64_t first = at_sample(start, static_cast<double>((sure.block + 2) * kHop));
  EXPECT_NEAR(tempo.beats_at(end) - before, 100.0 / 60.0 * static_cast<double>(end - first) / 1e9, 1e-6);
}

TEST(AudioTempo, ATapWhileTheSoundLeadsMovesNoBeat) {
  Tempo tempo;
  AudioTempo audio;
  SteadyBlocks blocks;
  const std::int64_t start = 10 * kSecond;
  std::int64_t taken = 0;
  for (int i = 0; i < 4 * kRate / kHop; ++i) {
    const audio::AudioFeatures f = blocks.next();
    taken = at_sample(start, static_cast<double>(f.end_sample));
    audio.hear(tempo, f, taken);
  }
  const double count = tempo.beats_at(taken + 1000);
  tempo.tap(taken + 1000);
  EXPECT_NEAR(tempo.beats_at(taken + 1000), count, 1e-9) << "the beat is the sound's";
  EXPECT_EQ(tempo.source(), Tempo::Source::audio);
}

TEST(AudioTempo, TheKickTrackLeadsAt120WithItsKicksOnTheBeats) {
  const std::vector<float> track = test::kick_track();
  audio::AnalysisOptions options;
  options.sample_rate = kRate;
  audio::AudioAnalysis analysis(options);
  Tempo tempo;
  AudioTempo audio;
  const std::int64_t start = 7 * kSecond;
  float best_confidence = 0.0f;
  for (std::size_t at = 0; at + kHop <= track.size(); at += kHop) {
    const audio::AudioFeatures f = analysis.process(track.data() + at);
    best_confidence = std::max(best_confidence, f.confidence);
    audio.hear(tempo, f, at_sample(start, static_cast<double>(f.end_sample)) + 20'000'000);
  }
  EXPECT_GE(best_confidence, AudioTempo::kMinConfidence) << "the threshold lets a steady kick lead";
  EXPECT_EQ(tempo.source(), Tempo::Source::audio);
  EXPECT_NEAR(tempo.bpm(), 120.0, 1.0);
  // The last kicks fall within a video frame (1/25 s: 0.08 beats at 120 BPM) of whole beats.
  for (double kick : test::kick_times()) {
    if (kick < 9.0) continue;
    const double count = tempo.beats_at(at_sample(start, kick * kRate) + 20'000'000);
    EXPECT_NEAR(count, std::round(count), 0.08) << "the kick at " << kick << " s";
  }
}

TEST(AudioTempo, KicksAtRandomTimesDoNotLead) {
  // 24 kicks at random times in 12 s: aubio guesses a tempo, but never with the confidence to lead.
  std::vector<float> track(static_cast<std::size_t>(12 * kRate), 0.0f);
  std::mt19937 random(5);
  std::uniform_real_distribution<double> when(0.0, 11.9);
  for (int i = 0; i < 24; ++i) test::add_kick(track, when(random), random);
  audio::AnalysisOptions options;
  audio::AudioAnalysis analysis(options);
  Tempo tempo;
  AudioTempo audio;
  float guessed = 0.0f;
  for (std::size_t at = 0; at + kHop <= track.size(); at += kHop) {
    const audio::AudioFeatures f = analysis.process(track.data() + at);
    guessed = std::max(guessed, f.bpm);
    audio.hear(tempo, f, at_sample(0, static_cast<double>(f.end_sample)));
  }
  EXPECT_GT(guessed, 0.0f) << "the analysis guessed a tempo";
  EXPECT_FALSE(audio.leading());
  EXPECT_EQ(tempo.source(), Tempo::Source::none);
  EXPECT_DOUBLE_EQ(tempo.bpm(), 120.0);
}

// ---- live, through a real JACK server ----------------------------------------------------

[[maybe_unused]] ::testing::Environment* const jack_server = ::testing::AddGlobalTestEnvironment(new test::JackServer);

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

app::SessionOptions headless_live(const std::string& stats) {
  app::SessionOptions o;
  o.input = "synth:ball?size=160x120&fps=25";
  o.style = "mosaic";
  o.window = false;
  o.frames = 25 * 120;  // at most 2 minutes: the show ends once the track is over
  o.presets_folder = "/nonexistent";
  o.osc_port = -1;
  o.oscquery_port = -1;
  o.stats_file = stats;
  return o;
}

// The show runs while a JACK client plays a 16 s kick track (32 kicks at
// 120 BPM: aubio is sure of the tempo after 8 to 11 s) into cubism-audio:audio_in
// from the first frame; it ends a second after the track. Every block the
// frame loop took reached the controls (Controls::hear); the stats count
// what it took: every onset, the beats the analysis gives the track (less a
// margin for the first beats it places while locking), the tempo, and the
// tempo clock led by the sound.
void hear_the_kick_track(app::SessionOptions o, const std::filesystem::path& stats_path) {
  const char* server = std::getenv("JACK_DEFAULT_SERVER");
  ASSERT_NE(server, nullptr);
  o.audio_in = "jack";
  o.audio_jack_server = server;
  o.tempo = "audio";
  constexpr int kKicks = 32;
  const std::vector<float> track = test::kick_track(false, kKicks);
  std::uint64_t offline_beats = 0;
  {
    audio::AnalysisOptions options;
    audio::AudioAnalysis analysis(options);
    for (std::size_t at = 0; at + kHop <= track.size(); at += kHop) offline_beats = analysis.process(track.data() + at).beats;
  }
  test::Player player(track, "cubism-live-test-player", server);
  ASSERT_TRUE(player.ok());
  ASSERT_EQ(player.rate(), kRate);
  app::Controls* controls = nullptr;
  bool connected = false;
  double tempo_bpm = 0.0;
  std::uint64_t heard = 0;
  std::chrono::steady_clock::time_point done_at{};
  const app::SessionResult result = app::run_live(
      o,
      [&](app::FrameReport& r) {
        if (!connected) {  // the input's port is there by the first frame (the server runs)
          connected = player.connect("cubism-audio:audio_in");
          if (connected) player.play();
          else if (r.k > 250) r.quit = true;  // never there: the assertion below says so
        }
        if (player.done() && done_at == std::chrono::steady_clock::time_point{}) done_at = std::chrono::steady_clock::now();
        if (done_at != std::chrono::steady_clock::time_point{} &&
            std::chrono::steady_clock::now() - done_at > std::chrono::seconds(1))
          r.quit = true;
        tempo_bpm = controls->router().tempo().bpm();
        heard = controls->blocks_heard();
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_TRUE(connected) << "cubism-audio:audio_in was not there to connect to";
  ASSERT_TRUE(result.stats.audio.has_value());
  const app::SessionStats::Audio& a = *result.stats.audio;
  EXPECT_EQ(a.device, "cubism-audio:audio_in");
  EXPECT_NEAR(static_cast<double>(a.onsets), kKicks, 2.0);
  EXPECT_GE(a.beats + 3, offline_beats) << "offline the analysis gives the track " << offline_beats << " beats";
  EXPECT_LE(a.beats, static_cast<std::uint64_t>(kKicks));
  EXPECT_NEAR(a.bpm, 120.0, 1.0);
  EXPECT_EQ(a.dropped, 0u);
  EXPECT_GT(a.blocks, static_cast<std::uint64_t>(kKicks / 2 * kRate / kHop));
  EXPECT_EQ(heard, a.blocks) << "every block taken went to the controls, by the last frame";
  EXPECT_EQ(result.stats.tempo_source, "audio");
  EXPECT_NEAR(tempo_bpm, 120.0, 1.0) << "the tempo clock follows the sound";

  const nlohmann::json stats = nlohmann::json::parse(read_text(stats_path));
  ASSERT_TRUE(stats.contains("audio")) << stats.dump();
  EXPECT_EQ(stats["audio"]["onsets"].get<std::uint64_t>(), a.onsets);
  EXPECT_EQ(stats["audio"]["beats"].get<std::uint64_t>(), a.beats);
  EXPECT_NEAR(stats["audio"]["bpm"].get<double>(), 120.0, 1.0);
  EXPECT_EQ(stats["audio"]["device"].get<std::string>(), "cubism-audio:audio_in");
  EXPECT_EQ(stats.value("tempo_source", ""), "audio");
}

TEST(LiveAudio, LiveHearsTheKickTrackThroughJackAndItsTempoLeads) {
  test::TempFolder folder("audio-live");
  const std::filesystem::path stats = folder.path() / "stats.json";
  hear_the_kick_track(headless_live(stats.string()), stats);
}

// The same with an input bank: input 0's controls (the performer's) hear it and its tempo follows.
TEST(LiveAudio, AnInputBankHearsItThroughInputZerosControls) {
  test::TempFolder folder("audio-live-bank");
  const std::filesystem::path stats = folder.path() / "stats.json";
  app::SessionOptions o = headless_live(stats.string());
  o.more_inputs = {"synth:pan?size=160x120&fps=25"};
  hear_the_kick_track(o, stats);
}

// A device that is not there is waited for: the show runs to its end without
// sound, the stats' audio object says nothing was heard; without --audio-in
// the stats have no audio object.
TEST(LiveAudio, AMissingDeviceIsWaitedForAndTheShowGoesOn) {
  test::TempFolder folder("audio-live-missing");
  const std::filesystem::path with_path = folder.path() / "with.json", without_path = folder.path() / "without.json";
  app::SessionOptions o = headless_live(with_path.string());
  o.frames = 20;
  o.audio_in = "jack";
  o.audio_jack_server = "cubism-no-such-server-" + std::to_string(::getpid());
  const app::SessionResult with = app::run_live(o);
  ASSERT_EQ(with.exit_code, 0) << with.error;
  EXPECT_EQ(with.stats.frames_out, 20);
  ASSERT_TRUE(with.stats.audio.has_value());
  EXPECT_EQ(with.stats.audio->blocks, 0u);
  EXPECT_EQ(with.stats.audio->device, "");
  EXPECT_EQ(with.stats.tempo_source, "none");
  EXPECT_EQ(nlohmann::json::parse(read_text(with_path))["audio"]["blocks"].get<int>(), 0);
  o.audio_in.clear();
  o.stats_file = without_path.string();
  const app::SessionResult without = app::run_live(o);
  ASSERT_EQ(without.exit_code, 0) << without.error;
  EXPECT_FALSE(without.stats.audio.has_value());
  EXPECT_FALSE(nlohmann::json::parse(read_text(without_path)).contains("audio"));
}

// What the flags ask of each other is bad input (status 2, one line), said before any window opens.
TEST(LiveAudio, TheFlagsBadInputIsOneLine) {
  const std::string live = "live --input synth:ball --frames 2 --no-midi --osc-port -1 ";
  const test::CommandResult tempo = test::run_cubism(live + "--tempo audio");
  EXPECT_EQ(tempo.status, 2) << tempo.output;
  EXPECT_NE(tempo.output.find("--tempo audio: needs --audio-in"), std::string::npos) << tempo.output;
  const test::CommandResult record = test::run_cubism(live + "--record-audio /tmp/never.wav");
  EXPECT_EQ(record.status, 2) << record.output;
  EXPECT_NE(record.output.find("--record-audio /tmp/never.wav: needs --audio-in"), std::string::npos) << record.output;
  const test::CommandResult link = test::run_cubism(live + "--audio-in jack --tempo audio --link");
  EXPECT_EQ(link.status, 2) << link.output;
  EXPECT_NE(link.output.find("--tempo audio and --link"), std::string::npos) << link.output;
  const test::CommandResult bad = test::run_cubism(live + "--tempo sometimes");
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("--tempo"), std::string::npos) << bad.output;
  const test::CommandResult help = test::run_cubism("live --help");
  for (const char* flag : {"--audio-in", "--audio-jack-server", "--record-audio", "--tempo"})
    EXPECT_NE(help.output.find(flag), std::string::npos) << flag;
}

}  // namespace
}  // namespace cubism

// The audio layer: the analysis of generated signals (a 120 BPM kick track,
// kicks with hi-hats, silence and hiss, white noise, sine sweeps), the WAV
// reader, the lock-free ring, the analysis allocating nothing per block, and
// sound in through a real JACK server (started by the ctest fixture, or by
// this binary when run alone; tests/jack_server.sh): a JACK client plays the
// kick track into the input's own port `cubism-audio:audio_in`, and into an
// RtAudio stream that takes the player as its device; a server that goes
// away and comes back is reconnected.
#include <gtest/gtest.h>

#include <jack/jack.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "audio/audio_analysis.hpp"
#include "audio/audio_file.hpp"
#include "audio/audio_input.hpp"
#include "audio/spsc_ring.hpp"
#include "audio_signals.hpp"
#include "jack_server.hpp"
#include "test_support.hpp"

#include "count_allocations.hpp"

namespace cubism {
namespace {

using namespace std::chrono_literals;
using test::kick_times;
using test::kick_track;
using test::kRate;
using test::Player;
using test::Sweep;
using test::white_noise;
constexpr double kFrame = 1.0 / 25.0;  // one video frame

// Every block's features, the signal analysed whole (its tail left out where it is not a whole block).
std::vector<audio::AudioFeatures> analyse(const std::vector<float>& samples, int rate = kRate) {
  audio::AnalysisOptions options;
  options.sample_rate = rate;
  audio::AudioAnalysis analysis(options);
  std::vector<audio::AudioFeatures> blocks;
  for (std::size_t at = 0; at + audio::AudioAnalysis::kHop <= samples.size(); at += audio::AudioAnalysis::kHop)
    blocks.push_back(analysis.process(samples.data() + at));
  return blocks;
}

double block_end_s(const audio::AudioFeatures& f) { return static_cast<double>(f.end_sample) / f.sample_rate; }

std::vector<double> onset_times(const std::vector<audio::AudioFeatures>& blocks) {
  std::vector<double> times;
  for (const auto& f : blocks)
    if (f.onset) times.push_back(f.onset_sample / f.sample_rate);
  return times;
}

// The features of the block that holds time t.
const audio::AudioFeatures& at_time(const std::vector<audio::AudioFeatures>& blocks, double t) {
  const auto index = static_cast<std::size_t>(t * kRate / audio::AudioAnalysis::kHop);
  return blocks.at(std::min(index, blocks.size() - 1));
}

// ---- analysis ---------------------------------------------------------------------

TEST(AudioAnalysis, KickTrackOnsetsFallWithinOneVideoFrameOfTheClicks) {
  const auto blocks = analyse(kick_track());
  const std::vector<double> onsets = onset_times(blocks);
  EXPECT_EQ(onsets.size(), 24u);
  for (double kick : kick_times()) {
    const auto nearest = std::min_element(onsets.begin(), onsets.end(),
                                          [&](double a, double b) { return std::fabs(a - kick) < std::fabs(b - kick); });
    ASSERT_NE(nearest, onsets.end());
    EXPECT_LE(std::fabs(*nearest - kick), kFrame) << "kick at " << kick << " s, nearest onset at " << *nearest << " s";
  }
  // The trigger itself (the block aubio reports it in: aubio looks ahead about 30 ms) comes after the click, within a video frame.
  for (const auto& f : blocks) {
    if (!f.onset) continue;
    const double reported = block_end_s(f);
    const double kick = std::round((f.onset_sample / kRate - 0.25) / 0.5) * 0.5 + 0.25;
    EXPECT_GE(reported, kick) << "an onset reported before its click";
    EXPECT_LE(reported - kick, kFrame) << "the onset of the click at " << kick << " s reported at " << reported << " s";
  }
  EXPECT_EQ(blocks.back().onsets, 24u);
}

// A metronome's beeps (jack_metro's kind: 20 ms of 880 Hz) in digital
// silence: every beep is an onset, whatever its place in the blocks (0.5 s is
// 46.875 blocks, so the beeps take every eighth of a block in turn). aubio's
// own gate, which drops an onset reported in a silent block, heard 3 in 8.
TEST(AudioAnalysis, EveryBeepOfAMetronomeInDigitalSilenceIsAnOnset) {
  std::vector<float> track(static_cast<std::size_t>(10.4 * kRate), 0.0f);
  std::vector<double> beeps;
  for (double at = 0.2; at < 10.0; at += 0.5) {
    beeps.push_back(at);
    const std::size_t first = static_cast<std::size_t>(at * kRate);
    for (std::size_t i = 0; i < static_cast<std::size_t>(0.02 * kRate); ++i)
      track[first + i] = 0.9f * static_cast<float>(std::sin(2.0 * M_PI * 880.0 * static_cast<double>(i) / kRate));
  }
  const auto blocks = analyse(track);
  const std::vector<double> onsets = onset_times(blocks);
  ASSERT_EQ(onsets.size(), beeps.size());
  for (std::size_t k = 0; k < beeps.size(); ++k)
    EXPECT_LE(std::fabs(onsets[k] - beeps[k]), kFrame) << "beep at " << beeps[k] << " s, onset at " << onsets[k] << " s";
}

TEST(AudioAnalysis, KickTrackTempoIs120WithinOneBpmAfter8Seconds) {
  const auto blocks = analyse(kick_track());
  for (const auto& f : blocks) {
    if (block_end_s(f) < 8.0) continue;
    ASSERT_NEAR(f.bpm, 120.0, 1.0) << "at " << block_end_s(f) << " s";
    EXPECT_NEAR(f.tempo, (120.0 - 60.0) / 140.0, 1.0 / 140.0);
  }
  // Beats: once locked (from 4 s), every beat aubio marks falls within a video frame of a kick, and none is missed.
  int beats_after_lock = 0;
  for (const auto& f : blocks) {
    if (!f.beat || f.beat_sample / kRate < 4.0) continue;
    ++beats_after_lock;
    const double t = f.beat_sample / kRate;
    const double kick = std::round((t - 0.25) / 0.5) * 0.5 + 0.25;
    EXPECT_LE(std::fabs(t - kick), kFrame) << "a beat at " << t << " s";
  }
  EXPECT_NEAR(beats_after_lock, 16, 1);  // kicks at 4.25 .. 11.75 s
  EXPECT_GT(blocks.back().confidence, 0.5f);
}

TEST(AudioAnalysis, KicksAndHatsGiveBothOnsetsTheTempoAndTheirBands) {
  const std::vector<float> track = kick_track(true);
  const auto blocks = analyse(track);
  EXPECT_NEAR(static_cast<double>(blocks.back().onsets), 48.0, 2.0);
  EXPECT_NEAR(blocks.back().bpm, 120.0, 1.0);
  // On a kick the low band leads; on a hat the high band does, the low band near nothing.
  double low_on_kicks = 0, high_on_kicks = 0, low_on_hats = 0, high_on_hats = 0;
  for (double kick : kick_times()) {
    if (kick < 2.0) continue;  // the gains have seen both by then
    const auto& k = at_time(blocks, kick + 0.004);
    const auto& h = at_time(blocks, kick + 0.25 + 0.004);
    low_on_kicks += k.low;
    high_on_kicks += k.high;
    low_on_hats += h.low;
    high_on_hats += h.high;
  }
  EXPECT_GT(low_on_kicks, 2 * low_on_hats);
  EXPECT_GT(high_on_hats, 0.5 * high_on_kicks);
  EXPECT_LT(low_on_hats, 0.1 * 20);
}

TEST(AudioAnalysis, SilenceAndHissGiveNoTriggersAndAreNotAmplified) {
  std::vector<float> quiet(static_cast<std::size_t>(5 * kRate), 0.0f);
  const std::vector<float> hiss = white_noise(5.0, 0.0001f, 3);  // about -85 dBFS RMS
  quiet.insert(quiet.end(), hiss.begin(), hiss.end());
  const auto blocks = analyse(quiet);
  for (const auto& f : blocks) {
    ASSERT_FALSE(f.onset) << "at " << block_end_s(f) << " s";
    ASSERT_FALSE(f.beat) << "at " << block_end_s(f) << " s";
    ASSERT_LT(f.level, 0.05f) << "at " << block_end_s(f) << " s";
    ASSERT_LT(f.peak, 0.06f);
    ASSERT_LT(std::max({f.low, f.mid, f.high}), 0.05f) << "at " << block_end_s(f) << " s";
  }
  EXPECT_EQ(blocks.back().onsets, 0u);
  EXPECT_EQ(blocks.back().beats, 0u);
  EXPECT_EQ(blocks.back().bpm, 0.0f);
}

TEST(AudioAnalysis, LoudThenSilentFallsToZeroAndTheGainReleasesSlowly) {
  std::vector<float> signal = white_noise(3.0, 0.5f, 5);
  signal.resize(signal.size() + static_cast<std::size_t>(3 * kRate), 0.0f);  // silence
  const std::vector<float> quieter = white_noise(6.0, 0.05f, 6);             // 20 dB down
  signal.insert(signal.end(), quieter.begin(), quieter.end());
  const auto blocks = analyse(signal);
  EXPECT_GT(at_time(blocks, 2.5).level, 0.8f);  // steady noise: near the top of the range
  for (double t = 3.1; t < 5.95; t += 0.1) EXPECT_EQ(at_time(blocks, t).level, 0.0f) << t;
  // Right after the silence the quieter noise reads low (the reference still remembers the loud part) ...
  const float after = at_time(blocks, 6.1).level;
  EXPECT_LT(after, 0.3f);
  // ... and rises as the reference relaxes: exp(-t / 4 s).
  const float later = at_time(blocks, 11.5).level;
  EXPECT_GT(later, 0.6f);
  EXPECT_GT(later, 2 * after);
}

TEST(AudioAnalysis, WhiteNoiseFillsEveryBandAndLevelIsSteady) {
  const auto blocks = analyse(white_noise(6.0, 0.3f, 9));
  // RMS of uniform noise: amplitude / sqrt(3); peaks near the amplitude.
  const auto& last = blocks.back();
  EXPECT_NEAR(last.level_raw, 0.3 / std::sqrt(3.0), 0.01);
  EXPECT_NEAR(last.peak_raw, 0.3, 0.02);
  // The bands' RMS add up to the whole (in power); white noise's power goes with bandwidth.
  EXPECT_NEAR(last.low_raw * last.low_raw + last.mid_raw * last.mid_raw + last.high_raw * last.high_raw,
              last.level_raw * last.level_raw, 0.15 * last.level_raw * last.level_raw);
  EXPECT_GT(last.high_raw, last.mid_raw);
  EXPECT_GT(last.mid_raw, last.low_raw);
  double low = 0, mid = 0, high = 0;
  int counted = 0;
  for (const auto& f : blocks) {
    if (block_end_s(f) < 1.0) continue;
    EXPECT_GT(f.level, 0.85f);
    EXPECT_GT(std::min({f.low, f.mid, f.high}), 0.05f) << "at " << block_end_s(f) << " s";
    low += f.low;
    mid += f.mid;
    high += f.high;
    ++counted;
  }
  // The low band holds 5 bins of the spectrum, so it flickers most; on average every band reads well up.
  EXPECT_GT(low / counted, 0.5);
  EXPECT_GT(mid / counted, 0.7);
  EXPECT_GT(high / counted, 0.7);
  EXPECT_LE(last.onsets, 6u) << "steady noise is no string of onsets";
}

TEST(AudioAnalysis, BandsFollowASineSweep) {
  const Sweep sweep;
  const auto blocks = analyse(sweep.samples(0.5f));
  const auto& at60 = at_time(blocks, sweep.time_of(60.0));
  EXPECT_GT(at60.low, 0.8f);
  EXPECT_LT(at60.mid, 0.2f);  // the window's leakage, 60 dB down, against the mid gain's floor
  EXPECT_LT(at60.mid_raw, 0.01f * at60.low_raw);
  EXPECT_LT(at60.high, 0.05f);
  const auto& at1k = at_time(blocks, sweep.time_of(1000.0));
  EXPECT_GT(at1k.mid, 0.8f);
  EXPECT_LT(at1k.low, 0.1f);
  EXPECT_LT(at1k.high, 0.1f);
  const auto& at8k = at_time(blocks, sweep.time_of(8000.0));
  EXPECT_GT(at8k.high, 0.8f);
  EXPECT_LT(at8k.low, 0.05f);
  EXPECT_LT(at8k.mid, 0.1f);
  // A sine's RMS is amplitude / sqrt(2), whichever band holds it.
  for (double f : {60.0, 1000.0, 8000.0}) {
    const auto& b = at_time(blocks, sweep.time_of(f));
    EXPECT_NEAR(std::max({b.low_raw, b.mid_raw, b.high_raw}), 0.5 / std::sqrt(2.0), 0.05) << f << " Hz";
    EXPECT_NEAR(b.level_raw, 0.5 / std::sqrt(2.0), 0.04) << f << " Hz";  // a block is less than a period of 60 Hz
  }
  // Across the crossovers the band that holds the sine hands over once: low, then mid (250 Hz), then high (4 kHz).
  int handovers = 0, previous = -1;
  for (const auto& b : blocks) {
    const double f = sweep.frequency_at(block_end_s(b) - 0.5 * audio::AudioAnalysis::kWindow / kRate);
    if (f > 220 && f < 290) continue;  // the window straddles the edge
    if (f > 3500 && f < 4600) continue;
    const float raw[3] = {b.low_raw, b.mid_raw, b.high_raw};
    const int loudest = static_cast<int>(std::max_element(raw, raw + 3) - raw);
    EXPECT_EQ(loudest, f < 250 ? 0 : f < 4000 ? 1 : 2) << f << " Hz";
    if (loudest != previous) ++handovers;
    previous = loudest;
  }
  EXPECT_EQ(handovers, 3);
}

TEST(AudioAnalysis, AnalysesAt44100Too) {
  // The kick track resampled to 44.1 kHz by the file reader: onsets and tempo as at 48 kHz.
  test::TempFolder folder("audio-44k");
  const auto wav = folder.path() / "kicks.wav";
  ASSERT_EQ(audio::write_wav16(wav, kick_track(), kRate), "");
  std::string error;
  const audio::AudioClip clip = audio::read_audio_file(wav, error, 44100);
  ASSERT_EQ(error, "");
  ASSERT_EQ(clip.sample_rate, 44100);
  const auto blocks = analyse(clip.samples, 44100);
  EXPECT_EQ(blocks.back().onsets, 24u);
  EXPECT_NEAR(blocks.back().bpm, 120.0, 1.0);
}

TEST(AudioAnalysis, ProcessAllocatesNothing) {
#ifdef CUBISM_COUNTS_ALLOCATIONS
  const std::vector<float> track = kick_track(true);
  audio::AudioAnalysis analysis;
  std::uint64_t blocks = 0;
  allocations = 0;
  counting_allocations = true;
  for (std::size_t at = 0; at + audio::AudioAnalysis::kHop <= track.size(); at += audio::AudioAnalysis::kHop) {
    analysis.process(track.data() + at);
    ++blocks;
  }
  counting_allocations = false;
  EXPECT_EQ(allocations, 0u) << "heap calls in " << blocks << " blocks";
  EXPECT_GT(analysis.latest().onsets, 40u);  // it did analyse
  // The counter counts: one vector's worth.
  counting_allocations = true;
  std::vector<int>* probe = new std::vector<int>(8);
  delete probe;
  counting_allocations = false;
  EXPECT_GE(allocations, 2u);
#else
  // aubio allocates with C's malloc, so the count replaces malloc itself, which
  // ASan and TSan own: this build cannot count. `make test` (Release) runs it.
  GTEST_SKIP() << "the sanitizers replace malloc themselves: the Release build (make test) counts the allocations";
#endif
}

// ---- the file reader and the ring -------------------------------------------------------

TEST(AudioFile, ReadsA16BitWavBackAtItsRateAndResampled) {
  test::TempFolder folder("audio-wav");
  const auto wav = folder.path() / "kicks.wav";
  const std::vector<float> track = kick_track();
  ASSERT_EQ(audio::write_wav16(wav, track, kRate), "");
  std::string error;
  const audio::AudioClip clip = audio::read_audio_file(wav, error);
  ASSERT_EQ(error, "");
  EXPECT_EQ(clip.sample_rate, kRate);
  ASSERT_EQ(clip.samples.size(), track.size());
  float worst = 0.0f;
  for (std::size_t i = 0; i < track.size(); ++i) worst = std::max(worst, std::fabs(clip.samples[i] - track[i]));
  EXPECT_LE(worst, 1.5f / 32767.0f);  // 16 bits' rounding (written at 32767, read at 32768 a unit)

  const audio::AudioClip half = audio::read_audio_file(wav, error, 24000);
  ASSERT_EQ(error, "");
  EXPECT_EQ(half.sample_rate, 24000);
  EXPECT_NEAR(static_cast<double>(half.samples.size()), track.size() / 2.0, 64.0);

  audio::read_audio_file(folder.path() / "missing.wav", error);
  EXPECT_NE(error.find("missing.wav"), std::string::npos) << error;
}

TEST(AudioFile, MixesStereoToMono) {
  // A stereo WAV through ffmpeg: left a 440 Hz sine, right silent -> mono at half its amplitude.
  test::TempFolder folder("audio-stereo");
  const auto wav = folder.path() / "stereo.wav";
  const std::string command = "ffmpeg -loglevel error -y -f lavfi -i 'sine=frequency=440:sample_rate=48000:duration=1' "
                              "-af 'pan=stereo|c0=c0|c1=0*c0' -c:a pcm_s16le '" + wav.string() + "'";
  ASSERT_EQ(std::system(command.c_str()), 0);
  std::string error;
  const audio::AudioClip clip = audio::read_audio_file(wav, error);
  ASSERT_EQ(error, "");
  const float peak = std::fabs(*std::max_element(clip.samples.begin(), clip.samples.end(),
                                                 [](float a, float b) { return std::fabs(a) < std::fabs(b); }));
  EXPECT_NEAR(peak, 0.125f / 2.0f, 0.01f);  // lavfi's sine has amplitude 1/8
}

TEST(SpscRing, HandsItemsOverInOrderAndRefusesWhenFull) {
  audio::SpscRing<int> ring(3);
  int out = 0;
  EXPECT_FALSE(ring.pop(out));
  EXPECT_TRUE(ring.push(1));
  EXPECT_TRUE(ring.push(2));
  EXPECT_TRUE(ring.push(3));
  EXPECT_FALSE(ring.push(4));
  ASSERT_TRUE(ring.pop(out));
  EXPECT_EQ(out, 1);
  EXPECT_TRUE(ring.push(4));
  for (int expected : {2, 3, 4}) {
    ASSERT_TRUE(ring.pop(out));
    EXPECT_EQ(out, expected);
  }
  EXPECT_FALSE(ring.pop(out));
}

TEST(SpscRing, TwoThreadsPassManyItemsWithoutLossOrReordering) {
  audio::SpscRing<std::uint64_t> ring(64);
  constexpr std::uint64_t kItems = 200'000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kItems;) {
      if (ring.push(i)) ++i;
      else std::this_thread::yield();  // full: let the consumer run (two loaded cores)
    }
  });
  std::uint64_t expected = 0, item = 0, wrong = 0;
  while (expected < kItems) {
    if (!ring.pop(item)) {
      std::this_thread::yield();
      continue;
    }
    if (item != expected) ++wrong;
    expected = item + 1;
  }
  producer.join();
  EXPECT_EQ(wrong, 0u) << "items lost or out of order";
}

// ---- devices ------------------------------------------------------------------------

TEST(AudioDevices, TheDevicesCommandListsAudioInputsAsJson) {
  const test::CommandResult result = test::run_cubism("devices --json");
  ASSERT_EQ(result.status, 0) << result.output;
  const std::size_t brace = result.output.find('{');
  ASSERT_NE(brace, std::string::npos) << result.output;
  const nlohmann::json json = nlohmann::json::parse(result.output.substr(brace));
  ASSERT_TRUE(json.contains("audio")) << result.output;
  ASSERT_TRUE(json["audio"].is_array());
  for (const auto& d : json["audio"]) {
    EXPECT_TRUE(d.contains("index") && d.contains("api") && d.contains("name")) << d.dump();
    EXPECT_GT(d["channels"].get<int>(), 0);
  }
  const test::CommandResult text = test::run_cubism("devices");
  EXPECT_NE(text.output.find("Audio inputs (RtAudio"), std::string::npos) << text.output;
  EXPECT_EQ(text.output.find("RtApi"), std::string::npos) << "RtAudio's own chatter is kept out: " << text.output;
}

TEST(AudioDevices, AnUnknownDeviceIsOneLineNamingIt) {
  audio::AudioInputOptions options;
  options.device = "no-such-sound-card";
  audio::AudioInput input(options);
  const std::string error = input.start();
  EXPECT_NE(error.find("no-such-sound-card"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  EXPECT_FALSE(input.connected());
}

// ---- through a real JACK server ---------------------------------------------------------

[[maybe_unused]] ::testing::Environment* const jack_server = ::testing::AddGlobalTestEnvironment(new test::JackServer);

// Drains the input as the frame loop would, until the player is done and `tail_s` more has passed.
audio::AudioFeatures drain_until_done(audio::AudioInput& input, const Player& player, double tail_s,
                                      std::vector<audio::AudioFeatures>* all = nullptr) {
  audio::AudioFeatures latest, f;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  std::chrono::steady_clock::time_point done_at{};
  while (std::chrono::steady_clock::now() < deadline) {
    while (input.pop(f)) {
      latest = f;
      if (all) all->push_back(f);
    }
    if (player.done() && done_at == std::chrono::steady_clock::time_point{}) done_at = std::chrono::steady_clock::now();
    if (done_at != std::chrono::steady_clock::time_point{} &&
        std::chrono::steady_clock::now() - done_at > std::chrono::duration<double>(tail_s))
      break;
    std::this_thread::sleep_for(20ms);
  }
  return latest;
}

TEST(AudioJack, TheInputPortHearsTheKickTrackAndItsBeats) {
  // The expected counts: the same track analysed offline.
  const std::vector<float> track = kick_track();
  const auto offline = analyse(track);
  audio::AudioInputOptions options;
  options.device = "jack";
  audio::AudioInput input(options);
  ASSERT_EQ(input.start(), "") << "the fixture's JACK server should be running";
  ASSERT_TRUE(input.connected());
  EXPECT_EQ(input.opened_name(), "cubism-audio:audio_in");
  Player player(track);
  ASSERT_TRUE(player.ok());
  ASSERT_EQ(player.rate(), kRate) << "jack_server.sh runs at 48 kHz";
  ASSERT_TRUE(player.connect(input.opened_name()));
  audio::AudioFeatures before;
  while (input.pop(before)) {
  }
  player.play();
  const audio::AudioFeatures last = drain_until_done(input, player, 0.5);
  const std::uint64_t onsets = last.onsets - before.onsets, beats = last.beats - before.beats;
  EXPECT_NEAR(static_cast<double>(onsets), 24.0, 2.0);
  EXPECT_NEAR(static_cast<double>(beats), static_cast<double>(offline.back().beats), 2.0);
  EXPECT_NEAR(last.bpm, 120.0, 1.0);
  EXPECT_EQ(input.dropped(), 0u);
  EXPECT_GT(input.blocks(), 12u * kRate / 512u);
}

TEST(AudioJack, AnRtAudioStreamTakesAnotherClientAsItsDevice) {
  // RtAudio's JACK backend lists the player as a capture device and connects to its port.
  std::vector<float> track = kick_track();
  track.resize(6 * kRate);  // 12 kicks
  Player player(track);
  ASSERT_TRUE(player.ok());
  std::vector<audio::AudioDevice> devices;
  audio::list_audio_devices(devices);
  const bool listed = std::any_of(devices.begin(), devices.end(), [](const audio::AudioDevice& d) {
    return d.api == "jack" && d.name.find("cubism-test-player") != std::string::npos && d.channels == 1;
  });
  EXPECT_TRUE(listed) << "RtAudio's JACK API lists the player";
  audio::AudioInputOptions options;
  options.device = "jack:cubism-test-player";
  options.jack_client = "cubism-rtaudio";
  audio::AudioInput input(options);
  ASSERT_EQ(input.start(), "");
  EXPECT_EQ(input.sample_rate(), kRate);
  std::this_thread::sleep_for(200ms);  // RtAudio connects its port as the stream starts
  audio::AudioFeatures before;
  while (input.pop(before)) {
  }
  player.play();
  const audio::AudioFeatures last = drain_until_done(input, player, 0.5);
  EXPECT_NEAR(static_cast<double>(last.onsets - before.onsets), 12.0, 2.0);
}

TEST(AudioJack, AServerThatGoesAwayIsReconnectedWhenItComesBack) {
  // A server of this test's own, stopped and started again under the same name.
  const std::string name = "cubism-audio-reconnect-" + std::to_string(::getpid());
  const std::string pidfile = (std::filesystem::temp_directory_path() / (name + ".pid")).string();
  const std::string script = "JACK_DEFAULT_SERVER='" + name + "' sh '" CUBISM_TEST_DATA "/jack_server.sh' ";
  audio::AudioInputOptions options;
  options.device = "jack";
  options.jack_server = name;
  options.wait = true;  // not there yet
  options.first_retry_ms = 50;
  options.max_retry_ms = 400;
  audio::AudioInput input(options);
  ASSERT_EQ(input.start(), "");
  EXPECT_FALSE(input.connected());
  ASSERT_EQ(std::system((script + "start '" + pidfile + "'").c_str()), 0);
  auto wait_for = [&](bool connected) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (input.connected() != connected && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(20ms);
    return input.connected() == connected;
  };
  EXPECT_TRUE(wait_for(true)) << "found once the server runs";
  const std::uint64_t blocks = input.blocks();
  std::this_thread::sleep_for(300ms);
  EXPECT_GT(input.blocks(), blocks) << "the dummy backend's silence is read";
  std::system((script + "stop '" + pidfile + "'").c_str());
  EXPECT_TRUE(wait_for(false)) << "the server's end is noticed";
  ASSERT_EQ(std::system((script + "start '" + pidfile + "'").c_str()), 0);
  EXPECT_TRUE(wait_for(true)) << "reconnected";
  EXPECT_EQ(input.reconnects(), 2u);
  const std::uint64_t again = input.blocks();
  std::this_thread::sleep_for(300ms);
  EXPECT_GT(input.blocks(), again);
  const std::vector<std::string> messages = input.take_messages();
  ASSERT_FALSE(messages.empty());
  EXPECT_NE(messages.back().find("is back"), std::string::npos) << messages.back();
  input.stop();
  std::system((script + "stop '" + pidfile + "'").c_str());
  std::filesystem::remove(pidfile + ".log");
}

}  // namespace
}  // namespace cubism

// The analysis of mono sound, one 512-sample block (aubio's hop) at a time:
// level (RMS, peak), three bands from aubio's phase vocoder (a 1024-sample
// Hann window: below 250 Hz, 250 Hz..4 kHz, above 4 kHz), onsets
// (aubio_onset, "hfc"), beats and tempo (aubio_tempo; its BPM refined by
// the recent onsets that fall on its beat grid: aubio's own period is only
// as fine as its hop, 2 BPM near 120). It runs where the
// samples are: on the audio thread live, at the render clock offline. Every
// buffer is allocated at construction; process() allocates nothing, locks
// nothing and never waits. One thread at a time calls it.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "audio/audio_features.hpp"
#include "audio/auto_gain.hpp"

namespace cubism::audio {

struct AnalysisOptions {
  int sample_rate = 48000;
  float low_mid_hz = 250.0f;    // the crossover between low and mid
  float mid_high_hz = 4000.0f;  // ... and between mid and high
  float release_s = 4.0f;       // the automatic gain's release (time constant)
  float floor = 0.002f;         // ... and its floor (-54 dBFS)
  float silence_db = -70.0f;    // no onset where aubio places one in sound quieter than this; a second of it, no beat
  std::string onset_method = "hfc";
};

class AudioAnalysis {
 public:
  static constexpr int kHop = 512;
  static constexpr int kWindow = 1024;

  explicit AudioAnalysis(const AnalysisOptions& options = {});
  ~AudioAnalysis();
  AudioAnalysis(const AudioAnalysis&) = delete;
  AudioAnalysis& operator=(const AudioAnalysis&) = delete;

  // Analyses the next kHop samples (mono, full scale 1) and returns this block's features.
  const AudioFeatures& process(const float* block);
  const AudioFeatures& latest() const { return features_; }
  const AnalysisOptions& options() const { return options_; }

 private:
  struct Aubio;
  AnalysisOptions options_;
  std::unique_ptr<Aubio> aubio_;
  int low_end_bin_, high_start_bin_;  // bins [1, low_end) are low, [low_end, high_start) mid, the rest high
  float band_scale_;                  // turns a band's summed squared magnitudes into its RMS
  AutoGain level_gain_, peak_gain_;
  std::array<AutoGain, 3> band_gains_;
  AudioFeatures features_;
  // The last onsets' positions (samples), oldest overwritten first.
  static constexpr int kOnsetHistory = 32;
  std::array<double, kOnsetHistory> onset_history_{};
  int onsets_held_ = 0, onset_next_ = 0;
  unsigned last_beat_ = 0;              // aubio_tempo_get_last of the block before
  float silence_rms_ = 0.0f;            // options.silence_db as an RMS
  int loud_hold_blocks_ = 1;            // a second of blocks
  int blocks_since_loud_ = 1 << 30;    // since the last block above the silence (held at loud_hold_blocks_)
  // The last blocks' peaks, raw and through the gain, by block index modulo
  // kRecentBlocks: where aubio places an onset (its delay back) is judged by them.
  static constexpr int kRecentBlocks = 16;
  static constexpr float kOnsetFloor = 0.0316f;  // -30 dB under the gain's peak
  struct RecentPeak {
    float raw = 0.0f, gained = 0.0f;
  };
  std::array<RecentPeak, kRecentBlocks> recent_peaks_{};
  // Whether the block holding `sample` or the two after it (aubio places an onset up to 20 ms before its sound) are loud enough for an onset there.
  bool loud_at(double sample) const;
  static constexpr float kSilenceDc = 1e-8f;  // added to what aubio's onset and tempo see (audio_analysis.cpp)
  float refined_bpm(float aubio_bpm) const;
};

}  // namespace cubism::audio

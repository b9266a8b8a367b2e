#include "audio/audio_analysis.hpp"

#include <aubio/aubio.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cubism::audio {

struct AudioAnalysis::Aubio {
  fvec_t* input = nullptr;       // the block, as aubio takes it
  fvec_t* onset_out = nullptr;   // one value: nonzero where an onset was found
  fvec_t* tempo_out = nullptr;   // one value: nonzero where a beat was found
  cvec_t* spectrum = nullptr;    // the phase vocoder's magnitudes (kWindow / 2 + 1)
  aubio_onset_t* onset = nullptr;
  aubio_tempo_t* tempo = nullptr;
  aubio_pvoc_t* pvoc = nullptr;

  ~Aubio() {
    if (pvoc) del_aubio_pvoc(pvoc);
    if (tempo) del_aubio_tempo(tempo);
    if (onset) del_aubio_onset(onset);
    if (spectrum) del_cvec(spectrum);
    if (tempo_out) del_fvec(tempo_out);
    if (onset_out) del_fvec(onset_out);
    if (input) del_fvec(input);
  }
};

namespace {

float step_seconds(const AnalysisOptions& options) {
  return static_cast<float>(AudioAnalysis::kHop) / static_cast<float>(std::max(1, options.sample_rate));
}

}  // namespace

AudioAnalysis::AudioAnalysis(const AnalysisOptions& options)
    : options_(options),
      aubio_(std::make_unique<Aubio>()),
      level_gain_(options.release_s, options.floor, step_seconds(options)),
      peak_gain_(options.release_s, options.floor, step_seconds(options)),
      band_gains_{AutoGain(options.release_s, options.floor, step_seconds(options)),
                  AutoGain(options.release_s, options.floor, step_seconds(options)),
                  AutoGain(options.release_s, options.floor, step_seconds(options))} {
  if (options.sample_rate < 8000) throw std::invalid_argument("audio analysis: a sample rate of at least 8000 Hz");
  const auto rate = static_cast<uint_t>(options.sample_rate);
  Aubio& a = *aubio_;
  a.input = new_fvec(kHop);
  a.onset_out = new_fvec(1);
  a.tempo_out = new_fvec(1);
  a.spectrum = new_cvec(kWindow);
  a.onset = new_aubio_onset(options.onset_method.c_str(), kWindow, kHop, rate);
  a.tempo = new_aubio_tempo("default", kWindow, kHop, rate);
  a.pvoc = new_aubio_pvoc(kWindow, kHop);
  if (!a.input || !a.onset_out || !a.tempo_out || !a.spectrum || !a.onset || !a.tempo || !a.pvoc)
    throw std::runtime_error("audio analysis: aubio could not be set up (onset method \"" + options.onset_method + "\")");
  // aubio drops an onset when the block it reports it in (its look-ahead
  // later) is silent, and after a short click in digital silence (a
  // metronome, a drum machine) that block often is: five clicks in eight went
  // unheard. So its gate lets every block through (the blocks it sees carry
  // a DC of 1e-8, -160 dBFS, lost in any sound, so that even digital silence
  // passes it) and ours judges the sound where aubio places the onset: the
  // loudest of that block and the two after it (aubio may place it up to
  // 20 ms early) must be above the silence and within
  // 30 dB of the automatic gain's peak (a kick's tail cut off 50 dB down is
  // no onset; a hi-hat 15 dB under the kicks is).
  aubio_onset_set_silence(a.onset, -200.0f);
  // aubio's tempo drops a beat it places in a silent block, and between two kicks
  // the block a beat is predicted in may be silent: its own gate lets every block
  // through, and a beat counts only within a second of a block louder than the silence.
  aubio_tempo_set_silence(a.tempo, -200.0f);
  silence_rms_ = std::pow(10.0f, options.silence_db / 20.0f);
  loud_hold_blocks_ = std::max(1, options.sample_rate / kHop);
  // The bands' edges in bins of the window's spectrum (bin k is k * rate / kWindow Hz).
  const float bin_hz = static_cast<float>(options.sample_rate) / kWindow;
  const int bins = kWindow / 2 + 1;
  low_end_bin_ = std::clamp(static_cast<int>(std::ceil(options.low_mid_hz / bin_hz)), 2, bins - 2);
  high_start_bin_ = std::clamp(static_cast<int>(std::ceil(options.mid_high_hz / bin_hz)), low_end_bin_ + 1, bins - 1);
  // Parseval over the half spectrum of a Hann-windowed block: the mean square of
  // the signal is 2 * sum |X_k|^2 / (N * sum w^2), with sum w^2 = 3N/8.
  band_scale_ = 2.0f / (static_cast<float>(kWindow) * 0.375f * static_cast<float>(kWindow));
  features_.sample_rate = options.sample_rate;
}

AudioAnalysis::~AudioAnalysis() = default;

const AudioFeatures& AudioAnalysis::process(const float* block) {
  Aubio& a = *aubio_;
  AudioFeatures& f = features_;
  float sum_squares = 0.0f, peak = 0.0f;
  for (int i = 0; i < kHop; ++i) {
    const float x = block[i];
    a.input->data[i] = x;
    sum_squares += x * x;
    peak = std::max(peak, std::fabs(x));
  }
  f.block += 1;
  f.end_sample += kHop;
  f.level_raw = std::sqrt(sum_squares / kHop);
  f.peak_raw = peak;
  f.level = level_gain_.apply(f.level_raw);
  f.peak = peak_gain_.apply(f.peak_raw);

  aubio_pvoc_do(a.pvoc, a.input, a.spectrum);
  const float* norm = a.spectrum->norm;
  const int bins = kWindow / 2 + 1;
  float energy[3] = {0.0f, 0.0f, 0.0f};
  for (int k = 1; k < bins; ++k) {  // bin 0 is DC: no band
    const int band = k < low_end_bin_ ? 0 : k < high_start_bin_ ? 1 : 2;
    energy[band] += norm[k] * norm[k];
  }
  float* raw[3] = {&f.low_raw, &f.mid_raw, &f.high_raw};
  float* value[3] = {&f.low, &f.mid, &f.high};
  for (int b = 0; b < 3; ++b) {
    *raw[b] = std::sqrt(energy[b] * band_scale_);
    *value[b] = band_gains_[b].apply(*raw[b]);
  }

  blocks_since_loud_ = f.level_raw > silence_rms_ ? 0 : std::min(blocks_since_loud_ + 1, loud_hold_blocks_);
  // The bands are taken: the DC that lets digital silence through aubio's gate (above) goes in now.
  for (int i = 0; i < kHop; ++i) a.input->data[i] += kSilenceDc;
  aubio_onset_do(a.onset, a.input, a.onset_out);
  recent_peaks_[static_cast<std::size_t>(f.block % kRecentBlocks)] = {f.peak_raw, f.peak};
  f.onset = a.onset_out->data[0] != 0.0f && loud_at(static_cast<double>(aubio_onset_get_last(a.onset)));
  if (f.onset) {
    f.onset_sample = static_cast<double>(aubio_onset_get_last(a.onset));
    f.onsets += 1;
    onset_history_[onset_next_] = f.onset_sample;
    onset_next_ = (onset_next_ + 1) % kOnsetHistory;
    onsets_held_ = std::min(onsets_held_ + 1, kOnsetHistory);
  }
  aubio_tempo_do(a.tempo, a.input, a.tempo_out);
  // A beat is where aubio moved its last beat: its output is the beat's fraction of
  // the block, 0 for a beat on the block's first sample (one in a few, at 120 BPM).
  const uint_t last_beat = aubio_tempo_get_last(a.tempo);
  f.beat = last_beat != last_beat_ && blocks_since_loud_ < loud_hold_blocks_;
  last_beat_ = last_beat;
  if (f.beat) {
    f.beat_sample = static_cast<double>(last_beat);
    f.beats += 1;
  }
  // A tempo once aubio has placed two beats (before that its estimate is a guess, hiss included).
  const float bpm = f.beats >= 2 ? refined_bpm(aubio_tempo_get_bpm(a.tempo)) : 0.0f;
  if (bpm > 0.0f) {
    f.bpm = bpm;
    f.confidence = std::clamp(aubio_tempo_get_confidence(a.tempo), 0.0f, 1.0f);
    f.tempo = std::clamp((bpm - 60.0f) / 140.0f, 0.0f, 1.0f);
  }
  return f;
}

bool AudioAnalysis::loud_at(double sample) const {
  const std::int64_t at = static_cast<std::int64_t>(sample) / kHop;  // the block the sample lies in
  float raw = 0.0f, gained = 0.0f;
  for (std::int64_t b = std::max<std::int64_t>(at, 0); b <= at + 2 && b <= features_.block; ++b) {
    if (features_.block - b >= kRecentBlocks) continue;  // older than the blocks kept (aubio's delay is 4)
    const RecentPeak& p = recent_peaks_[static_cast<std::size_t>(b % kRecentBlocks)];
    raw = std::max(raw, p.raw);
    gained = std::max(gained, p.gained);
  }
  return raw > silence_rms_ && gained >= kOnsetFloor;
}

// Least squares of the onsets on aubio's beat grid: each of the last onsets
// within 12% of a period of a grid line (counted from the newest onset) is
// a point (its beat number, its time); the slope is the period. Twice, the
// second time on the first's grid. aubio's BPM where too few onsets
// (6, over 4 beats) fall on the grid or the fit strays over 5% from it.
float AudioAnalysis::refined_bpm(float aubio_bpm) const {
  if (aubio_bpm <= 0.0f || onsets_held_ < 6) return aubio_bpm;
  const double aubio_period = 60.0 * options_.sample_rate / aubio_bpm;
  const double newest = onset_history_[(onset_next_ + kOnsetHistory - 1) % kOnsetHistory];
  double period = aubio_period;
  for (int pass = 0; pass < 2; ++pass) {
    double sum_n = 0, sum_t = 0, sum_nn = 0, sum_nt = 0, lowest = 0;
    int count = 0;
    for (int i = 0; i < onsets_held_; ++i) {
      const double t = onset_history_[i] - newest;
      const double k = t / period;
      const double n = std::round(k);
      if (std::fabs(k - n) > 0.12 || n < -16) continue;
      sum_n += n;
      sum_t += t;
      sum_nn += n * n;
      sum_nt += n * t;
      lowest = std::min(lowest, n);
      ++count;
    }
    const double denominator = count * sum_nn - sum_n * sum_n;
    if (count < 6 || lowest > -4 || denominator <= 0) return aubio_bpm;
    const double slope = (count * sum_nt - sum_n * sum_t) / denominator;
    if (std::fabs(slope - aubio_period) > 0.05 * aubio_period) return aubio_bpm;
    period = slope;
  }
  return static_cast<float>(60.0 * options_.sample_rate / period);
}

}  // namespace cubism::audio

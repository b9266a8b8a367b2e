// What the analysis says of one block of sound (512 samples, aubio's hop):
// the plain value every later layer reads (modulation sources, the panel's
// meters, the stats). Normalised values are 0..1; the raw ones are linear,
// full scale 1 (a full-scale sine has an RMS of 0.707).
#pragma once

#include <cstdint>

namespace cubism::audio {

struct AudioFeatures {
  std::int64_t block = -1;      // this block's index since the analysis began (-1: none yet)
  std::int64_t end_sample = 0;  // samples analysed through the end of this block
  int sample_rate = 0;

  // 0..1 through the automatic gain (audio/auto_gain.hpp): level is the RMS,
  // peak the largest |sample|; the bands' RMS below 250 Hz, 250 Hz..4 kHz, above 4 kHz.
  float level = 0.0f, peak = 0.0f, low = 0.0f, mid = 0.0f, high = 0.0f;
  // The same before the gain, linear (full scale 1).
  float level_raw = 0.0f, peak_raw = 0.0f, low_raw = 0.0f, mid_raw = 0.0f, high_raw = 0.0f;

  // Triggers: true in the block where aubio detected one. Detection lags the
  // sound by aubio's look-ahead (a few blocks); *_sample is where aubio
  // places the event itself (samples since the start, its delay taken off).
  bool onset = false;
  bool beat = false;
  double onset_sample = -1.0;  // the last onset's position (-1: none yet)
  double beat_sample = -1.0;   // the last beat's position (-1: none yet)

  // Tempo: aubio's last estimate (0 until it has one) and its confidence
  // (0..1); tempo is the BPM mapped onto 0..1 over 60..200 BPM (held at the ends).
  float bpm = 0.0f;
  float confidence = 0.0f;
  float tempo = 0.0f;

  // Running counts through this block.
  std::uint64_t onsets = 0;
  std::uint64_t beats = 0;
};

}  // namespace cubism::audio

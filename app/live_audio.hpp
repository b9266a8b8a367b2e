// Sound in, live (`live --audio-in DEVICE`): the show's audio input
// (audio/audio_input.hpp) as the frame loop takes it. Once a frame, before
// the controls' before_slice, take() pops every analysed block the input's
// ring holds (never waiting) and hands each, in order, to Controls::hear
// (the audio bindings) and, with `--tempo audio`, to the tempo clock
// (controllers::AudioTempo); it counts the onsets and beats of the blocks
// it took (the stats' audio object: counted at the render clock) and keeps
// the newest block for the panel's meters. Nothing there allocates.
// A device not there is waited for and reconnected by the input's own
// watcher; what it says goes to the log from check_in(), a few times a
// second, off the frame's path.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "app/failure.hpp"
#include "app/session.hpp"
#include "audio/audio_features.hpp"
#include "audio/audio_input.hpp"
#include "controllers/tempo.hpp"
#include "render/performer_screen.hpp"

namespace cubism::app {

class Controls;

// What --audio-in, --record-audio and --tempo ask of each other: bad input
// when --record-audio or --tempo audio come without --audio-in, or --tempo
// audio with --link (two clocks cannot both lead), or --tempo is neither
// "default" nor "audio".
Failure check_audio_options(const SessionOptions& options);

class LiveAudio {
 public:
  // How long a detected onset or beat lights its lamp on the panel.
  static constexpr std::int64_t kFlashNs = 120'000'000;

  // The input `options.audio_in` names, started (waited for if not there);
  // nullptr without --audio-in, or when it cannot start (said once, as a
  // warning: the show goes on without sound).
  static std::unique_ptr<LiveAudio> start(const SessionOptions& options);
  explicit LiveAudio(const SessionOptions& options);

  // Once a frame, before the controls' before_slice, at the frame's steady time.
  void take(Controls& controls, std::int64_t now_ns);
  // A few times a second: what the input said since (lost, back, waiting) to the log.
  void check_in();
  // The meters' reading at now_ns (the newest block taken).
  render::AudioLevels levels(std::int64_t now_ns) const;
  // Stops the input; the stats' audio object.
  SessionStats::Audio finish();

  const audio::AudioFeatures& latest() const { return latest_; }
  std::uint64_t onsets() const { return onsets_; }
  std::uint64_t beats() const { return beats_; }

 private:
  std::string start_input();

  audio::AudioInput input_;
  bool lead_tempo_ = false;  // --tempo audio
  controllers::AudioTempo tempo_;
  audio::AudioFeatures block_, latest_;
  std::uint64_t onsets_ = 0, beats_ = 0, blocks_ = 0;
  std::int64_t onset_ns_ = 0, beat_ns_ = 0;  // when the last onset and beat were taken
  bool said_connected_ = false;
};

}  // namespace cubism::app

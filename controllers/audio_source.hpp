#pragma once
// The sources of sound a binding can follow (`audio = "low"` in the bindings
// file): the analysis's levels, bands and tempo (continuous, 0..1) and its
// triggers (onset, beat). A change or an action an audio source caused
// carries it as its cause: a cause is a control-log line (>= 1), none (-1),
// or an audio source (audio_cause(), <= -2), written in the log as
// "cause": "audio.low".
#include <array>
#include <cstdint>
#include <string_view>

namespace cubism::controllers {

enum class AudioSource : std::uint8_t { level, low, mid, high, onset, beat, bpm };

inline constexpr std::array<std::string_view, 7> kAudioSourceNames = {"level", "low",  "mid", "high",
                                                                      "onset", "beat", "bpm"};

// "level", "low", ... (without the "audio." of a cause).
constexpr std::string_view to_string(AudioSource source) { return kAudioSourceNames[static_cast<int>(source)]; }
// The source a name gives (to_string's inverse); false for an unknown name.
constexpr bool parse_audio_source(std::string_view name, AudioSource& out) {
  for (std::size_t i = 0; i < kAudioSourceNames.size(); ++i)
    if (kAudioSourceNames[i] == name) return out = static_cast<AudioSource>(i), true;
  return false;
}
// onset and beat fire; the others hold a value.
constexpr bool is_trigger(AudioSource source) { return source == AudioSource::onset || source == AudioSource::beat; }

constexpr std::int64_t audio_cause(AudioSource source) { return -2 - static_cast<std::int64_t>(source); }
// The source a cause names; false for a log line or none.
constexpr bool audio_source_of_cause(std::int64_t cause, AudioSource& out) {
  if (cause > -2 || cause < audio_cause(AudioSource::bpm)) return false;
  out = static_cast<AudioSource>(-2 - cause);
  return true;
}

}  // namespace cubism::controllers

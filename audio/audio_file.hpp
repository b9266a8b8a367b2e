// Sound from a file (WAV, FLAC, or the audio track of a video) as mono
// float, for the tests and offline rendering. Decoded through FFmpeg's
// libraries, which the project already links for video; channels are
// averaged and, where asked, resampled (libswresample).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace cubism::audio {

struct AudioClip {
  std::vector<float> samples;  // mono, full scale 1
  int sample_rate = 0;
};

// The file's first audio stream, mono, at the file's own rate (target_rate 0)
// or resampled to target_rate (e.g. 48000). On failure: an empty clip and
// `error` says why in one line naming the file. max_seconds > 0: a sound
// longer than that is refused (decoding stops there, so memory stays bounded).
AudioClip read_audio_file(const std::filesystem::path& path, std::string& error, int target_rate = 0,
                          double max_seconds = 0.0);

// Writes mono samples as a 16-bit PCM WAV (the tests' generated tracks).
// "" or one line saying why not.
std::string write_wav16(const std::filesystem::path& path, const std::vector<float>& samples, int sample_rate);

}  // namespace cubism::audio

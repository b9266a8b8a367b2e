// Sound in, live: an RtAudio capture device (ALSA, PulseAudio, JACK as
// RtAudio sees them) or `jack`, an input port of our own (`cubism-audio:audio_in`)
// that other JACK clients connect to. The samples arrive on the backend's
// own thread (RtAudio's callback, JACK's process callback), are mixed to
// mono, cut into 512-sample blocks and analysed there (audio::AudioAnalysis);
// each block's features go into a single-producer/single-consumer ring that
// the frame loop drains with pop(): nothing on that path allocates, locks or
// waits, and a full ring drops the block (counted) instead of blocking the
// audio. A watcher thread notices a device that vanished (the backend says
// so, or no samples for stall_ms) and reopens it, at once and then with the
// cameras' back-off (capture/reconnect_backoff.hpp: 250 ms doubling to 4 s).
//
// The JACK port is made through libjack directly, not RtAudio's JACK
// backend: RtAudio opens a JACK "device" only as a connection to another
// client's ports (its ports named "inport N"), so it can offer neither a
// port that exists with nothing connected nor the name `audio_in`.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "audio/audio_analysis.hpp"
#include "audio/audio_features.hpp"
#include "audio/spsc_ring.hpp"
#include "audio/wav_recorder.hpp"

class RtAudio;
typedef struct _jack_client jack_client_t;
typedef struct _jack_port jack_port_t;

namespace cubism::audio {

// One capture device as RtAudio lists it.
struct AudioDevice {
  int index = 0;        // its place in the whole list (every API), as a device spec may name it
  std::string api;      // "alsa", "pulse", "jack"
  std::string name;     // RtAudio's name for it
  int channels = 0;     // input channels
  int preferred_rate = 0;
  bool is_default = false;  // the API's default input
};

// Every capture device of every API RtAudio has here (for `cubism devices`).
// The backends' own chatter is kept off stderr. Returns "" or one line
// naming each API that could not be asked, "; " between them (an API
// without a server just has no devices).
std::string list_audio_devices(std::vector<AudioDevice>& out);

struct AudioInputOptions {
  // "jack": our own JACK input port; "default": the first API's default input;
  // N: the device at index N of list_audio_devices; else a part of a device's
  // name. "alsa:", "pulse:" or "jack:" first keeps to that API ("alsa:default").
  std::string device = "default";
  std::string jack_client = "cubism-audio";  // the JACK client's name (port: CLIENT:audio_in; JACK adds "-01" if taken); not "cubism", which live's MIDI ports take on JACK
  std::string jack_server;             // the JACK server to join ("": JACK_DEFAULT_SERVER, else JACK's default)
  int sample_rate = 48000;             // asked of an RtAudio device (JACK: the server's rate)
  bool wait = false;                   // a device not there at start is waited for (else: an error)
  int stall_ms = 2000;                 // no samples for this long: the device is lost
  int first_retry_ms = 250;            // back-off between reopen attempts, doubling ...
  int max_retry_ms = 4000;             // ... up to this
  std::size_t ring_blocks = 256;       // the features ring (256 blocks: 2.7 s at 48 kHz)
  AnalysisOptions analysis;            // its sample_rate is the device's
  // Non-empty: every sample read (mono, as analysed) is also written to this
  // WAV file (`live --record-audio`), off the audio thread
  // (audio/wav_recorder.hpp: 32-bit float at the device's rate, written as
  // FILE.wav.partial.wav and renamed into place by stop()). start() fails
  // at once, whatever `wait` says, where the file cannot be begun (a partial
  // in the way, a folder there); the recording opens with the device (a
  // failure then is said and the sound goes on unrecorded); a device lost and
  // found again gets the time it was away as silence (from the steady clock),
  // so the file's time stays the show's; one that comes back at another
  // rate ends the recording there (said).
  std::filesystem::path record_path;
  std::size_t record_ring_blocks = WavRecorder::kDefaultRingBlocks;  // the recording's ring (1024 blocks: 11 s at 48 kHz)
};

// Whether this binary makes a JACK port of its own (CUBISM_WITH_JACK, libjack):
// without it `jack` is refused (start() says why); RtAudio's devices remain.
bool jack_port_built_in();

class AudioInput {
 public:
  explicit AudioInput(AudioInputOptions options);
  ~AudioInput();
  AudioInput(const AudioInput&) = delete;
  AudioInput& operator=(const AudioInput&) = delete;

  // Opens the device and starts reading. "" or one line saying why not (no
  // such device, no JACK server); with `wait`, a device not there is "" and
  // looked for by the watcher.
  std::string start();
  // No device: the caller feeds on_samples itself (interleaved, channels >=
  // 1), from one thread: the analysis and the recording (record_path) are
  // made at `sample_rate` as opening a device would make them (tests; a
  // player of our own). "" or why the recording could not be opened.
  std::string start_without_device(int sample_rate);
  // Closes the device and finishes the recording (record_path), if any: ""
  // or one line saying why the file could not be finished.
  std::string stop();

  // The consumer's side (one thread, e.g. the frame loop): the oldest block's
  // features not taken yet; false when none waits. Never blocks.
  bool pop(AudioFeatures& out) { return ring_.pop(out); }

  bool connected() const { return connected_.load(std::memory_order_acquire); }
  int sample_rate() const { return sample_rate_.load(std::memory_order_relaxed); }
  // What is open: the device's name, or the JACK port's full name ("cubism-audio:audio_in"). Not for the frame loop (copies).
  std::string opened_name() const;
  // Lines for the log, oldest first, since the last call ("audio: lost ...", "audio: ... back"). Not for the frame loop.
  std::vector<std::string> take_messages();

  std::uint64_t blocks() const { return blocks_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }  // ring full
  std::uint64_t overflows() const { return overflows_.load(std::memory_order_relaxed); }  // the device's own overruns
  // Times the watcher opened the device: after a loss, or first found when start() waited for it.
  std::uint64_t reconnects() const { return reconnects_.load(std::memory_order_relaxed); }
  // The recording (record_path): samples in the file so far (silence for what was dropped or lost
  // included), and samples the recorder's full ring dropped (silence in the file).
  std::uint64_t recorded_samples() const { return recorder_ ? recorder_->written() : 0; }
  std::uint64_t record_dropped() const { return recorder_ ? recorder_->dropped() : 0; }

  // The audio thread's entry (public for the backends' callbacks): `frames`
  // interleaved frames of `channels` samples.
  void on_samples(const float* interleaved, unsigned frames, unsigned channels);
  void on_lost() { lost_.store(true, std::memory_order_release); }
  void on_overflow() { overflows_.fetch_add(1, std::memory_order_relaxed); }

 private:
  std::string open_device();  // "" or why not; on success the stream runs
  std::string open_rtaudio();
  std::string open_jack();
  void close_device();
  void watch();
  void say(std::string line);
  // The opening thread, before the stream starts: the recording begun at `rate`, or the time lost as silence. "" or why not.
  std::string begin_recording(int rate);
  void record_or_say(int rate);  // begin_recording; a failure is said and the device opens unrecorded

  AudioInputOptions options_;
  SpscRing<AudioFeatures> ring_;
  std::unique_ptr<AudioAnalysis> analysis_;  // the audio thread's while a stream runs; the watcher's while none does
  std::array<float, AudioAnalysis::kHop> hop_{};
  int fill_ = 0;

  std::unique_ptr<RtAudio> rtaudio_;
  std::uint64_t rtaudio_errors_at_open_ = 0;
  unsigned rtaudio_channels_ = 1;
  jack_client_t* jack_ = nullptr;
  jack_port_t* jack_port_ = nullptr;

  std::atomic<bool> connected_ = false;
  std::atomic<bool> lost_ = false;
  std::atomic<int> sample_rate_ = 0;
  std::atomic<std::int64_t> last_samples_ns_ = 0;
  std::atomic<std::uint64_t> blocks_ = 0, dropped_ = 0, overflows_ = 0, reconnects_ = 0;

  mutable std::mutex mutex_;  // opened_name_, messages_
  std::string opened_name_;
  std::vector<std::string> messages_;

  std::atomic<bool> running_ = false;
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::thread watcher_;

  std::unique_ptr<WavRecorder> recorder_;      // made when record_path is set
  std::atomic<bool> recording_ = false;        // the audio thread pushes each block into recorder_
  bool record_ended_ = false;                  // the opening thread's: the recording ended (a rate change)
  std::int64_t lost_at_ns_ = 0;                // the opening thread's: when the device was lost (0: it was not)
};

}  // namespace cubism::audio

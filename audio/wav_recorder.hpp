// The sound `live --record-audio FILE.wav` writes: every mono block the
// audio thread analysed, as a WAV file (RIFF, one channel, 32-bit IEEE
// float at the input's rate). Float, not 16-bit PCM: the file holds the very
// samples live analysed, so `render --audio FILE.wav` runs the same analysis
// on the same numbers. A plain RIFF writer of our own, not FFmpeg's wav
// muxer: the header is 58 bytes, written at open and its two sizes fixed up
// as the data grows, and nothing on the writer's side needs a codec.
//
// Threads: the audio thread calls push() once per 512-sample block; it copies
// the block into a lock-free single-producer/single-consumer ring (allocated
// at open), never locks, never waits, never allocates. A full ring drops the
// block (counted) and the next block that fits carries how many samples were
// dropped before it: the writer writes silence for them, so the file's time
// stays the sound's time. A writer thread of its own drains the ring every
// 20 ms into the file and rewrites the header's sizes about once a second.
//
// Files, as capture/input_recorder.hpp's for --record-input: while recording
// FILE.wav.partial.wav (a WAV that plays as far as its header's sizes say:
// what a crash leaves is usable), created exclusively (one already there is
// never removed or written over: open refuses); after finish() FILE.wav, the
// partial renamed into place (an earlier regular file there is replaced; a
// symlink records into its target; anything else there is refused at open);
// after abort() nothing new. A RIFF file holds at most 4 GiB: past it (6.2
// hours at 48 kHz) the samples are not written, counted as dropped.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "audio/audio_analysis.hpp"
#include "audio/spsc_ring.hpp"

namespace cubism::audio {

class WavRecorder {
 public:
  struct Block {
    std::uint64_t silence_before = 0;  // samples dropped just before this block (the writer writes zeros)
    std::uint32_t count = 0;           // samples held (kHop, fewer for the last block)
    std::array<float, AudioAnalysis::kHop> samples{};
  };
  static constexpr std::size_t kDefaultRingBlocks = 1024;  // 11 s at 48 kHz (2 MiB)

  explicit WavRecorder(std::size_t ring_blocks = kDefaultRingBlocks);
  ~WavRecorder();  // aborts a recording not finished
  WavRecorder(const WavRecorder&) = delete;
  WavRecorder& operator=(const WavRecorder&) = delete;

  // Whether a recording to `path` could begin (a symlink followed, nothing
  // but a regular file there, no partial in the way): "" or open()'s line.
  static std::string check(const std::filesystem::path& path);
  // Starts a recording at `sample_rate` (1..768000) to `path`. "" or one line
  // naming the file and what is wrong; nothing is left behind then.
  std::string open(const std::filesystem::path& path, int sample_rate);
  // The audio thread: the next `count` (<= kHop) samples. Never blocks.
  void push(const float* samples, std::uint32_t count);
  // `count` samples of silence before the next block pushed (a device away for
  // a while); the producer's side, called while no producer runs.
  void add_silence(std::uint64_t count) { pending_silence_ += count; }
  // Writes what the ring holds, fixes the header and renames the file into
  // place; the producer must have stopped. "" or one line.
  std::string finish();
  // Stops and removes the partial file.
  void abort();

  bool is_open() const { return open_; }
  int sample_rate() const { return rate_; }
  std::uint64_t written() const { return written_.load(std::memory_order_relaxed); }  // samples in the file (silence included)
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }  // samples the full ring refused (silence in the file)
  // A write error of the writer thread ("" none): the recording stopped there.
  std::string error() const;
  const std::filesystem::path& path() const { return path_; }

 private:
  // Where a recording to `path` goes (its symlinks followed) and its partial; "" or why it cannot.
  static std::string resolve(const std::filesystem::path& path, std::filesystem::path& final_path,
                             std::filesystem::path& partial);
  void run_writer();
  bool drain();                 // writer: the ring into the file; false on a write error
  bool write_samples(const float* samples, std::uint64_t count);
  bool write_silence(std::uint64_t count);
  bool fix_header();
  void stop_writer();

  SpscRing<Block> ring_;
  std::uint64_t pending_silence_ = 0;  // the producer's: dropped since the last block that fitted
  std::filesystem::path path_, final_, partial_;
  std::FILE* file_ = nullptr;
  int rate_ = 0;
  bool open_ = false;
  std::uint64_t data_samples_ = 0;  // the writer's: samples in the data chunk
  bool full_ = false;               // the writer's: the RIFF size limit was reached
  std::atomic<std::uint64_t> written_ = 0, dropped_ = 0;
  std::atomic<bool> running_ = false;
  std::atomic<bool> failed_ = false;
  std::string error_;  // set by the writer before failed_ (release), read after (acquire)
  std::thread writer_;
};

}  // namespace cubism::audio

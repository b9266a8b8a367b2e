// Recording the output while performing (`live --record-output FILE`):
// H.264 (x264 ultrafast, one encoder thread) in MKV or fragmented MP4,
// written packet by packet to FILE itself, so a crash leaves a file that
// plays up to its last moments. RecorderOutput is the Output an OutputSet
// feeds (its frames encoded on the set's thread for it; live: dropped and
// counted when the encoder is behind, never waited for).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "capture/frame.hpp"
#include "render/h264_writer.hpp"
#include "render/output.hpp"
#include "render/output_set.hpp"

namespace cubism::render {

class RecorderOutput final : public Output {
 public:
  using Output::begin;
  using Output::present;
  explicit RecorderOutput(std::filesystem::path file) : file_(std::move(file)) {}
  ~RecorderOutput() override;  // a recording still open is closed as abort() leaves it
  Needs needs() const override { return Needs::pixels; }
  int frames_queued() const override { return 4; }  // about 130 ms at 30 fps
  // bad_input: "--record-output: ..." (an odd size, a folder that is not there).
  OutputStatus begin(const OutputFormat& format) override;
  // The encoder's thread. failure: the recording stops here (the show goes on).
  OutputStatus write(const capture::PixelBuffer& pixels, std::int64_t number) override;
  // Encodes what the encoder holds, closes the file.
  OutputStatus finish() override;
  // Closes as a crash would: no trailer, no index; the file is left and plays to there.
  void abort() override;
  const std::filesystem::path& file() const { return file_; }

 private:
  std::filesystem::path file_;
  H264Writer writer_;
  bool stopped_ = false;  // a write failed (a full disk): finish() closes without a second message
};

// Transitional, for the app's frame loops until they feed an OutputSet: a
// RecorderOutput on a PixelLane of its own, fed by hand.
class OutputRecorder {
 public:
  OutputRecorder() = default;
  ~OutputRecorder();  // finishes a recording still open
  OutputRecorder(const OutputRecorder&) = delete;
  OutputRecorder& operator=(const OutputRecorder&) = delete;

  // Frame loop: "" or what is wrong (an odd size, a folder that is not there).
  std::string open(const std::filesystem::path& file, int width, int height, double fps);
  // Frame loop: never blocks. False when the frame was dropped (the encoder is behind).
  bool offer(const capture::PixelBuffer& frame);
  // Frame loop: encodes what is queued, closes the file. "" or what went wrong.
  std::string finish();
  // Stops as a crash would: the encoder thread ends and the file is left as it is (tests).
  void abandon();

  std::int64_t offered() const { return recorder_ ? recorder_->counts().offered : 0; }
  std::int64_t dropped() const { return recorder_ ? recorder_->counts().dropped : 0; }
  std::int64_t written() const { return recorder_ ? recorder_->counts().written : 0; }
  // The encoder's first failure, once (the recording stopped; the show goes on); else empty.
  std::string take_error();

 private:
  std::unique_ptr<RecorderOutput> recorder_;
  PixelLane lane_;
  void collect_failure();

  std::int64_t number_ = 0;
  std::string error_, failure_;  // error_: until taken; failure_: for finish()
  bool open_ = false;
};

}  // namespace cubism::render

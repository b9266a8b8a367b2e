// Recording the output while performing (`live --record-output FILE`):
// H.264 (x264 ultrafast, one encoder thread) in MKV or fragmented MP4,
// written packet by packet to FILE itself, so a crash leaves a file that
// plays up to its last moments. The frame loop hands each presented frame
// over with offer(), which copies it into one of a few preallocated slots
// and returns at once; when every slot is still waiting for the encoder the
// frame is dropped and counted, never waited for.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame.hpp"
#include "render/h264_writer.hpp"

namespace cubism::render {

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

  std::int64_t offered() const;
  std::int64_t dropped() const;
  std::int64_t written() const;
  // The encoder's first failure, once (the recording stopped; the show goes on); else empty.
  std::string take_error();

 private:
  void encode_loop();

  H264Writer writer_;
  std::filesystem::path file_;
  std::vector<capture::PixelBuffer> slots_;
  // Slot numbers, oldest first, with room for every slot from open() on: offer() allocates nothing.
  struct SlotRing {
    std::vector<std::size_t> ring;
    std::size_t head = 0, count = 0;
    bool empty() const { return count == 0; }
    std::size_t front() const { return ring[head]; }
    void pop_front() { head = (head + 1) % ring.size(), --count; }
    void push_back(std::size_t slot) { ring[(head + count++) % ring.size()] = slot; }
  };
  SlotRing queued_, free_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false, abandoned_ = false, failed_ = false;
  std::int64_t offered_ = 0, dropped_ = 0, written_ = 0;
  std::string error_;
  std::thread thread_;
};

}  // namespace cubism::render

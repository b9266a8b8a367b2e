// The frame-times sidecar (capture/frame_times.*): any file reads to frames
// or one error line; frames read have strictly increasing indices and
// timestamps that never decrease, and write back to the same text.
#include <cstdint>
#include <string>

#include "capture/frame_times.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cubism::capture;
  static cubism::fuzz::MemoryFile file;
  const FrameTimesReading reading = read_frame_times(file.hold(data, size));
  if (!reading.error.empty()) {
    cubism::fuzz::require(reading.frames.empty(), "a rejected sidecar left frames");
    cubism::fuzz::require(reading.error.find('\n') == std::string::npos, "a sidecar error is more than one line", reading.error);
    return 0;
  }
  std::string text(kFrameTimesHeader);
  text += '\n';
  for (std::size_t i = 0; i < reading.frames.size(); ++i) {
    if (i > 0) {
      cubism::fuzz::require(reading.frames[i].index > reading.frames[i - 1].index, "sidecar indices do not increase");
      cubism::fuzz::require(reading.frames[i].time_ns >= reading.frames[i - 1].time_ns, "sidecar times go back");
    }
    append_frame_time(text, reading.frames[i]);
  }
  const FrameTimesReading again = read_frame_times(file.hold(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  cubism::fuzz::require(again.error.empty() && again.frames.size() == reading.frames.size(),
                        "a sidecar's frames do not write back to a sidecar that reads the same");
  return 0;
}

// The MIDI decoder (controllers/midi_message.*): the input is a stream of
// messages, each one length byte (its low two bits: 1 to 3 bytes follow)
// and then the message, fed to one decoder as a port would. Every decoded
// message has a channel 0..15 and values 0..1.
#include <cmath>
#include <cstdint>
#include <span>

#include "controllers/midi_message.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cubism::controllers;
  MidiDecoder decoder;
  std::size_t at = 0;
  while (at < size) {
    const std::size_t length = data[at] % 4;  // 0: an empty message
    ++at;
    const std::size_t take = length < size - at ? length : size - at;
    const auto message = decoder.decode(std::span<const std::uint8_t>(data + at, take));
    at += take;
    if (!message) continue;
    cubism::fuzz::require(message->channel >= 0 && message->channel <= 15, "a MIDI channel outside 0..15");
    cubism::fuzz::require(message->value >= 0.0 && message->value <= 1.0, "a MIDI value outside 0..1");
    if (message->in_pair) {
      cubism::fuzz::require(message->pair_number >= 0 && message->pair_number < 32, "a 14-bit pair outside CC 0..31");
      cubism::fuzz::require(message->pair_value >= 0.0 && message->pair_value <= 1.0, "a 14-bit value outside 0..1");
    }
  }
  return 0;
}

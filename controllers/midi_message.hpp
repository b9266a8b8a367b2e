#pragma once
// MIDI bytes to messages, normalised at the edge: values become 0..1, the
// core never sees a raw byte. A decoder per port pairs 14-bit controllers
// (CC n = MSB for n < 32, CC n + 32 = its LSB; an MSB resets the LSB to 0,
// as the MIDI spec says).
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace cubism::controllers {

enum class MidiType : std::uint8_t {
  control_change,
  note_on,
  note_off,
  pitch_bend,
  program_change,
  clock,      // 24 per quarter note
  start,
  stop,
  continue_,  // "continue"
};

struct MidiMessage {
  MidiType type = MidiType::control_change;
  int channel = 0;        // 0..15 (bindings write 1..16)
  int number = 0;         // CC number, note, or program
  double value = 0.0;     // 0..1: CC / 127, velocity / 127, program / 127, pitch bend / 16383 (0.5 centre)
  // For CC 0..63: the 14-bit reading of the pair it belongs to, 0..1, and that pair's MSB number (0..31).
  bool in_pair = false;
  int pair_number = -1;
  double pair_value = 0.0;
};

// "" for a well-formed MIDI message (whether Cubism uses it or not), else
// what is wrong with it: no status byte, too short or too long for its
// status, a data byte of 0x80 or more.
std::string_view midi_problem(std::span<const std::uint8_t> bytes);

class MidiDecoder {
 public:
  // One message from one complete MIDI message (1 to 3 bytes); nullopt for
  // messages Cubism does not use (aftertouch, sysex, active sensing ...) and
  // for malformed ones (midi_problem says what is wrong).
  std::optional<MidiMessage> decode(std::span<const std::uint8_t> bytes);

 private:
  std::array<std::array<std::uint8_t, 32>, 16> msb_{};
  std::array<std::array<std::uint8_t, 32>, 16> lsb_{};
};

}  // namespace cubism::controllers

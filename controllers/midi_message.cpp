#include "controllers/midi_message.hpp"

namespace cubism::controllers {

namespace {

// The bytes a message of this status has, status included; 0 for a system
// exclusive (any length).
std::size_t message_length(std::uint8_t status) {
  if (status < 0xF0) {
    switch (status & 0xF0) {
      case 0xC0:  // program change
      case 0xD0:  // channel pressure
        return 2;
      default: return 3;
    }
  }
  switch (status) {
    case 0xF0: return 0;
    case 0xF1:  // time code quarter frame
    case 0xF3:  // song select
      return 2;
    case 0xF2: return 3;  // song position
    default: return 1;    // tune request, end of exclusive, real time
  }
}

}  // namespace

std::string_view midi_problem(std::span<const std::uint8_t> bytes) {
  if (bytes.empty()) return "an empty MIDI message";
  if (bytes[0] < 0x80) return "a MIDI message without a status byte";
  const std::size_t length = message_length(bytes[0]);
  if (length == 0) return "";
  if (bytes.size() < length) return "a MIDI message cut short";
  if (bytes.size() > length) return "a MIDI message with bytes beyond its end";
  for (std::size_t i = 1; i < length; ++i)
    if (bytes[i] >= 0x80) return "a MIDI data byte with its top bit set";
  return "";
}

std::optional<MidiMessage> MidiDecoder::decode(std::span<const std::uint8_t> bytes) {
  if (!midi_problem(bytes).empty()) return std::nullopt;
  const std::uint8_t status = bytes[0];
  MidiMessage m;
  switch (status) {
    case 0xF8: m.type = MidiType::clock; return m;
    case 0xFA: m.type = MidiType::start; return m;
    case 0xFB: m.type = MidiType::continue_; return m;
    case 0xFC: m.type = MidiType::stop; return m;
    default: break;
  }
  if (status < 0x80 || status >= 0xF0) return std::nullopt;
  m.channel = status & 0x0F;
  const int kind = status & 0xF0;
  const auto data = [&](std::size_t i) { return i < bytes.size() ? static_cast<int>(bytes[i] & 0x7F) : -1; };
  switch (kind) {
    case 0x80:
    case 0x90: {
      if (data(2) < 0) return std::nullopt;
      m.type = kind == 0x90 && data(2) > 0 ? MidiType::note_on : MidiType::note_off;
      m.number = data(1);
      m.value = data(2) / 127.0;
      return m;
    }
    case 0xB0: {
      if (data(2) < 0) return std::nullopt;
      m.type = MidiType::control_change;
      m.number = data(1);
      m.value = data(2) / 127.0;
      auto& msb = msb_[static_cast<std::size_t>(m.channel)];
      auto& lsb = lsb_[static_cast<std::size_t>(m.channel)];
      if (m.number < 32) {
        msb[static_cast<std::size_t>(m.number)] = static_cast<std::uint8_t>(data(2));
        lsb[static_cast<std::size_t>(m.number)] = 0;
        m.in_pair = true;
        m.pair_number = m.number;
      } else if (m.number < 64) {
        lsb[static_cast<std::size_t>(m.number - 32)] = static_cast<std::uint8_t>(data(2));
        m.in_pair = true;
        m.pair_number = m.number - 32;
      }
      if (m.in_pair) {
        const auto p = static_cast<std::size_t>(m.pair_number);
        m.pair_value = ((msb[p] << 7) | lsb[p]) / 16383.0;
      }
      return m;
    }
    case 0xC0:
      if (data(1) < 0) return std::nullopt;
      m.type = MidiType::program_change;
      m.number = data(1);
      m.value = data(1) / 127.0;
      return m;
    case 0xE0:
      if (data(2) < 0) return std::nullopt;
      m.type = MidiType::pitch_bend;
      m.value = ((data(2) << 7) | data(1)) / 16383.0;
      return m;
    default:
      return std::nullopt;
  }
}

}  // namespace cubism::controllers

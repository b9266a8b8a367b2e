#pragma once
// What a device delivered, before any binding interprets it: MIDI bytes, an
// OSC message, a HID report. Fixed-size, so device threads hand events over
// without allocating and the control log can record them as they came.
#include <array>
#include <cstdint>
#include <string_view>

namespace cubism::controllers {

enum class DeviceKind : std::uint8_t { midi, osc, hid };

// A fixed-capacity string: device and port names, OSC addresses and string arguments.
template <std::size_t Capacity>
class FixedString {
 public:
  FixedString() = default;
  FixedString(std::string_view text) { assign(text); }  // NOLINT: implicit, like std::string
  // Keeps the first Capacity - 1 bytes; returns false if that cut the text.
  bool assign(std::string_view text) {
    size_ = static_cast<std::uint16_t>(text.size() < Capacity ? text.size() : Capacity - 1);
    for (std::size_t i = 0; i < size_; ++i) data_[i] = text[i];
    data_[size_] = '\0';
    return size_ == text.size();
  }
  std::string_view view() const { return {data_.data(), size_}; }
  const char* c_str() const { return data_.data(); }
  bool empty() const { return size_ == 0; }
  bool operator==(std::string_view other) const { return view() == other; }

 private:
  std::array<char, Capacity> data_{};
  std::uint16_t size_ = 0;
};

// One OSC argument: types f (float32), d (double), i (int32), h (int64), s (string), T/F (booleans).
struct OscArgument {
  char type = 'f';
  double number = 0.0;      // f, d, i, h, T (1), F (0)
  FixedString<64> text;     // s
};

struct DeviceEvent {
  static constexpr std::size_t kMaxBytes = 64;
  static constexpr std::size_t kMaxArguments = 4;

  DeviceKind kind = DeviceKind::midi;
  std::int64_t arrival_ns = 0;   // steady clock when the device thread received it
  FixedString<64> device;        // MIDI: port name; HID: "vvvv:pppp"; OSC: sender address
  // MIDI bytes (status + data) or a HID report.
  std::array<std::uint8_t, kMaxBytes> bytes{};
  std::uint8_t byte_count = 0;
  // OSC.
  FixedString<128> address;
  std::array<OscArgument, kMaxArguments> arguments{};
  std::uint8_t argument_count = 0;
  bool truncated = false;        // more bytes or arguments came than fit: counted as a bad message

  std::string_view bytes_view() const {
    return {reinterpret_cast<const char*>(bytes.data()), byte_count};
  }
};

std::string_view to_string(DeviceKind kind);

}  // namespace cubism::controllers

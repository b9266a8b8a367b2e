// HID report fields (controllers/bindings.*: read_hid_field, the built-in
// gamepad layout, device selectors). The input's first 24 bytes describe a
// field as a binding may (offset, bit, width, signedness, a finite range
// with max above min, centred, a dead zone 0 .. 0.5); the rest is the report.
// Every field read from a report long enough is a position 0..1; the gamepad
// fields likewise; the report taken as text is a device selector or one line.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "controllers/bindings.hpp"
#include "controllers/device_event.hpp"
#include "controllers/hid_input.hpp"
#include "tests/fuzz/fuzz_support.hpp"

namespace {

double read_double(const std::uint8_t* p) {
  double value;
  std::memcpy(&value, p, sizeof value);
  return value;
}

void require_position(bool read, double position) {
  if (read) cubism::fuzz::require(position >= 0.0 && position <= 1.0, "a HID field reads outside 0..1");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cubism::controllers;
  constexpr std::size_t kHeader = 24;
  if (size < kHeader) return 0;
  HidField field;
  field.offset = data[0] % static_cast<int>(DeviceEvent::kMaxBytes);
  field.bit = data[1] % 8;
  field.width = 1 + data[2] % 32;
  field.is_signed = data[3] & 1;
  field.centred = data[3] & 2;
  field.min = read_double(data + 4);
  field.max = read_double(data + 12);
  const double dead_zone = (data[20] | data[21] << 8) / 65536.0 * 0.5;  // 0 .. 0.5, as bindings accept
  if (!(std::isfinite(field.min) && std::isfinite(field.max) && field.max > field.min)) return 0;
  const std::uint8_t* report = data + kHeader;
  const std::size_t report_size = size - kHeader;
  double position = -1.0;
  require_position(read_hid_field(field, dead_zone, report, report_size, position), position);
  static const char* const kGamepad[] = {"left_x", "left_y", "right_x", "right_y", "button_1", "button_16"};
  for (const char* name : kGamepad) {
    HidField pad;
    cubism::fuzz::require(gamepad_field(name, pad), "a built-in gamepad field is unknown");
    position = -1.0;
    require_position(read_hid_field(pad, dead_zone, report, report_size, position), position);
  }
  HidSelector selector;
  const std::string error =
      parse_hid_selector(std::string_view(reinterpret_cast<const char*>(report), report_size), selector);
  cubism::fuzz::require(error.find('\n') == std::string::npos, "a HID selector error is more than one line", error);
  return 0;
}

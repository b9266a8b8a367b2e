// Bindings (controllers/bindings.*): any TOML text parses or gives one line;
// bindings that parse format to TOML that parses back to the same text, and
// shape any position into 0..1.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "controllers/bindings.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cubism::controllers;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Bindings bindings;
  const std::string error = parse_bindings(text, "fuzz.toml", bindings);
  if (!error.empty()) {
    cubism::fuzz::require(bindings.list.empty(), "rejected bindings changed the output");
    cubism::fuzz::require(error.find('\n') == std::string::npos, "a bindings error is more than one line", error);
    return 0;
  }
  const std::string formatted = format_bindings(bindings);
  Bindings again;
  cubism::fuzz::require(parse_bindings(formatted, "formatted.toml", again).empty(),
                        "parsed bindings format to TOML they reject");
  cubism::fuzz::require(format_bindings(again) == formatted, "formatted bindings do not read back to themselves");
  for (const Binding& b : bindings.list) {
    for (double position : {0.0, 0.25, 0.5, 1.0}) {
      const double v = b.shape(position);
      cubism::fuzz::require(v >= 0.0 && v <= 1.0, "a binding shapes a position outside 0..1");
    }
  }
  return 0;
}

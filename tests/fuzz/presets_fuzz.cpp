// Presets (controllers/presets.*): any TOML text parses against every style's
// parameters or gives one line; a preset that parses formats to TOML that
// parses back to the same preset.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "controllers/presets.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cubism::controllers;
  const auto& params = cubism::fuzz::all_params();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Preset preset;
  preset.name = "fuzz";
  const std::string error = parse_preset(text, "fuzz.toml", params, preset);
  if (!error.empty()) {
    cubism::fuzz::require(preset.values.empty() && preset.style.empty(), "a rejected preset changed the output");
    cubism::fuzz::require(error.find('\n') == std::string::npos, "a preset error is more than one line", error);
    return 0;
  }
  cubism::fuzz::require(std::isfinite(preset.fade_seconds) && preset.fade_seconds >= 0.0,
                        "a preset's fade is not a finite, non-negative time");
  for (const auto& [id, value] : preset.values) {
    const auto& spec = params.spec(id);
    cubism::fuzz::require(value >= spec.min && value <= spec.max, "a preset value is outside its parameter's range");
  }
  const std::string formatted = format_preset(preset, params);
  Preset again;
  again.name = "fuzz";
  cubism::fuzz::require(parse_preset(formatted, "formatted.toml", params, again).empty(),
                        "a parsed preset formats to TOML it rejects");
  cubism::fuzz::require(format_preset(again, params) == formatted, "a formatted preset does not read back to itself");
  return 0;
}

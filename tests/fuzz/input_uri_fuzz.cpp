// Input URIs (capture/make_source.cpp, docs/architecture.md "Names"): any
// text makes a source or one error line. Sources are made, never opened: no
// device, camera or file is touched.
#include <cstdint>
#include <string>

#include "capture/frame_source.hpp"
#include "capture/synthetic_source.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cubism::capture;
  const std::string uri(reinterpret_cast<const char*>(data), size);
  std::string error;
  const auto source = make_source(uri, SourceOptions{}, error);
  if (!source) {
    cubism::fuzz::require(!error.empty() && error.find('\n') == std::string::npos,
                          "a refused input URI gave no error, or more than one line", error);
  }
  if (uri.starts_with("synth:")) {
    std::string synth_error;
    if (const auto spec = parse_synthetic_uri(uri, synth_error)) {
      cubism::fuzz::require(spec->width > 0 && spec->height > 0 && spec->fps > 0.0,
                            "a synthetic input has no size or rate");
    }
  }
  return 0;
}

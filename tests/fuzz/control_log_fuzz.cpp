// Control logs (controllers/control_log.*): any file reads to events or one
// "FILE:LINE: what" line, never an exception; every event read is in order and finite.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "controllers/control_log.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static cubism::fuzz::MemoryFile file;
  std::vector<cubism::controllers::LoggedEvent> events;
  const std::string error =
      cubism::controllers::read_control_log(file.hold(data, size), cubism::fuzz::all_params(), events);
  if (!error.empty()) {
    cubism::fuzz::require(events.empty(), "a rejected control log left events");
    cubism::fuzz::require(error.find('\n') == std::string::npos, "a control log error is more than one line", error);
    return 0;
  }
  double previous = -INFINITY;
  for (const auto& e : events) {
    cubism::fuzz::require(std::isfinite(e.t) && e.t >= previous, "a control log event's t is out of order");
    cubism::fuzz::require(std::isfinite(e.value), "a control log value is not finite");
    previous = e.t;
  }
  return 0;
}

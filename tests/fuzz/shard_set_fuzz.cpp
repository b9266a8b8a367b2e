// Shard sets (live/shard_set.*, docs/formats.md "Shard sets"): any text
// parses to a set or one line; a set that parses writes JSON that parses back
// to the same JSON, and every surface can be sampled at any time.
#include <cmath>
#include <cstdint>
#include <string>

#include "live/shard_set.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using cubism::live::ShardSet;
  const std::string text(reinterpret_cast<const char*>(data), size);
  ShardSet set;
  const std::string error = ShardSet::parse(text, set);
  if (!error.empty()) {
    cubism::fuzz::require(error.find('\n') == std::string::npos, "a shard set error is more than one line", error);
    return 0;
  }
  const std::string json = set.to_json();
  ShardSet again;
  cubism::fuzz::require(ShardSet::parse(json, again).empty(), "a parsed shard set writes JSON it rejects");
  cubism::fuzz::require(again.to_json() == json, "a shard set's JSON does not read back to itself");
  for (double frames : {0.0, 1.5, 1e6}) {
    const double t = set.local_time(frames, 25.0, frames / 12.0);
    cubism::fuzz::require(std::isfinite(t), "a shard set's local time is not finite");
    for (const auto& line : set.lines) line.at(t);
    for (const auto& ellipse : set.ellipses) ellipse.at(t);
  }
  return 0;
}

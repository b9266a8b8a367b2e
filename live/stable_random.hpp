// Stable pseudo-random values: pure functions of a few integers, so a
// style's random choices repeat for a seed and do not depend on the order
// in which frames or solids are visited.
#pragma once

#include <cstdint>

namespace cubism::live {

// A value in [0, 1) from three integers (a seed, an element, a quantity).
inline float hash01(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  std::uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
                    (c + 0x94D049BB133111EBull) * 0x94D049BB133111EBull;
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 29;
  return static_cast<float>(x >> 40) / static_cast<float>(1ull << 24);
}

// The seed a style's random choices use: the run's seed (`--seed`, the
// style's constructor) while the style's `STYLE.seed` parameter is 0, so a
// run that never touches it looks as it always did; any other value of the
// parameter, a seed of its own (a splitmix64 of both), so each step of a
// reseed (app::Controls, the `reseed` action) gives new choices.
inline std::uint64_t reseeded(std::uint64_t seed, int variant) {
  if (variant == 0) return seed;
  std::uint64_t z = seed ^ (static_cast<std::uint64_t>(variant) * 0x9E3779B97F4A7C15ull + 0xD1B54A32D192ED03ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace cubism::live

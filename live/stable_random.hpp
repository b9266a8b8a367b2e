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

}  // namespace cubism::live

// Counter-based randomness for the renderers: a value depends only on its key (seed,
// pixel, channel...), so parallel rendering is deterministic for any thread count.
#pragma once

#include <cstdint>

namespace skinmap::sim {

// SplitMix64's finaliser: a bijective, well-mixed 64-bit hash.
inline std::uint64_t counter_hash(std::uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  x ^= x >> 31;
  return x;
}

}  // namespace skinmap::sim

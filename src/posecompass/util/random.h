// Counter-based random numbers: a draw depends only on (seed, stream keys,
// draw index), never on thread scheduling, so any subset or shard of a pool is
// generated identically on any thread count.
#pragma once

#include <cstdint>

namespace posecompass {

// SplitMix64's finaliser: a bijective 64-bit mix with good avalanche.
constexpr uint64_t MixBits(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A stream of draws keyed by (seed, a, b): draw k is MixBits(key + k * golden),
// i.e. SplitMix64 started at the key.
class CounterRng {
 public:
  constexpr CounterRng(uint64_t seed, uint64_t a, uint64_t b)
      : state_(MixBits(MixBits(MixBits(seed) ^ a) ^ b)) {}
  constexpr uint64_t NextBits() {
    state_ += 0x9e3779b97f4a7c15ULL;
    uint64_t x = state_;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  constexpr double NextUniform() { return static_cast<double>(NextBits() >> 11) * 0x1.0p-53; }
  // Uniform in [-half_width, half_width).
  constexpr double NextSymmetric(double half_width) {
    return half_width * (2.0 * NextUniform() - 1.0);
  }
  // Uniform integer in [0, n) (n > 0), by rejection so there is no modulo bias.
  uint64_t NextBelow(uint64_t n) {
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    uint64_t x = NextBits();
    while (x >= limit) x = NextBits();
    return x % n;
  }

 private:
  uint64_t state_;
};

}  // namespace posecompass

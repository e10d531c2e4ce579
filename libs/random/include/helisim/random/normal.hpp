#pragma once
/// @file normal.hpp
/// Seeded, platform-independent Gaussian numbers for every noise source of the simulation.
///
/// std::mt19937_64 is specified bit for bit by the C++ standard, but std::normal_distribution (and even
/// std::uniform_real_distribution) are implementation-defined, so the same seed would give different noise with
/// libstdc++ and libc++. Here the uniforms are the top 53 bits of the engine's output, u = (x >> 11) * 2^-53, and
/// the normals come from Marsaglia's polar method (Marsaglia & Bray 1964):
///
///     v1, v2 = 2u - 1 until s = v1^2 + v2^2 in (0, 1);   n1 = v1 sqrt(-2 ln s / s),  n2 = v2 sqrt(-2 ln s / s)
///
/// which uses only +, *, /, sqrt (IEEE-exact) and std::log (glibc: correctly rounded in practice, < 1 ulp). Seeds are
/// spread with splitmix64 (Steele, Lea & Flood 2014) so that neighbouring seeds and stream numbers give unrelated
/// streams.

#include <cmath>
#include <cstdint>
#include <random>

namespace helisim::random {

/// splitmix64 finalizer: a bijective 64-bit mix.
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

/// The seed of stream `stream` of a run seeded with `seed` (one stream per noise source).
inline std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) {
  return splitmix64(splitmix64(seed) ^ (0xD1B54A32D192ED03ULL * (stream + 1)));
}

/// Standard normal numbers N(0, 1) from a seeded mt19937_64; no allocation, 5 kB of state.
class NormalRng {
 public:
  explicit NormalRng(std::uint64_t seed = 1) : engine_(seed) {}
  void seed(std::uint64_t s) {
    engine_.seed(s);
    has_spare_ = false;
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double v1, v2, s;
    do {
      v1 = 2.0 * uniform() - 1.0;
      v2 = 2.0 * uniform() - 1.0;
      s = v1 * v1 + v2 * v2;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v2 * f;
    has_spare_ = true;
    return v1 * f;
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace helisim::random

// Seeded random streams for reproducible experiments.
//
// Every run of an experiment draws from its own stream, derived from the
// experiment seed and the run's index only, so results never depend on how
// runs are scheduled across threads. The engine is the standard
// std::mt19937_64 (its output sequence is fixed by the C++ standard); the
// conversions below are written out because the standard distributions are
// allowed to differ between library implementations.
#ifndef POLICY_REUSE_COMMON_RANDOM_H_
#define POLICY_REUSE_COMMON_RANDOM_H_

#include <cstdint>
#include <random>
#include <string>

#include "absl/status/status.h"

namespace policy_reuse {

using Rng = std::mt19937_64;

// A generator for `stream` of the experiment seeded with `seed`. Distinct
// (seed, stream) pairs give statistically independent sequences.
inline Rng MakeRng(uint64_t seed, uint64_t stream) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(stream), static_cast<uint32_t>(stream >> 32),
                    0x9e3779b9u};
  return Rng(seq);
}

// The full state of `rng` as text (the standard's operator<< form), and
// back: a generator restored with LoadRngState continues the exact sequence
// of the one saved. INVALID_ARGUMENT on text that is not such a state.
std::string SaveRngState(const Rng& rng);
absl::Status LoadRngState(const std::string& state, Rng& rng);

// Uniform double in [0, 1) with 53 random bits.
inline double UniformUnit(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Uniform double in [lo, hi).
inline double UniformIn(Rng& rng, double lo, double hi) {
  return lo + (hi - lo) * UniformUnit(rng);
}

// Uniform integer in [0, n), n > 0, without modulo bias (Lemire's method).
inline uint32_t UniformIndex(Rng& rng, uint32_t n) {
  uint64_t x = rng() >> 32;
  uint64_t m = x * n;
  auto low = static_cast<uint32_t>(m);
  if (low < n) {
    const uint32_t threshold = (0u - n) % n;
    while (low < threshold) {
      x = rng() >> 32;
      m = x * n;
      low = static_cast<uint32_t>(m);
    }
  }
  return static_cast<uint32_t>(m >> 32);
}

// True with probability p.
inline bool Bernoulli(Rng& rng, double p) { return UniformUnit(rng) < p; }

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_RANDOM_H_

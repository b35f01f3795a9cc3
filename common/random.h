// Seeded random streams for reproducible experiments.
//
// Every run of an experiment draws from its own stream, derived from the
// experiment seed and the run's index only, so results never depend on how
// runs are scheduled across threads. The engine is pcg-cpp's `pcg64`
// (O'Neill's PCG XSL-RR 128/64: a 128-bit LCG with a selectable odd
// increment, 64-bit output), about 2 ns a draw where std::mt19937_64 took 6
// (docs/performance.md); its output sequence is fixed by its published
// algorithm, not by a library implementation. The conversions below are
// written out because the standard distributions are allowed to differ
// between library implementations.
//
// Thread safety: an Rng is a plain value; use one per thread (each run of an
// experiment has its own).
#ifndef POLICY_REUSE_COMMON_RANDOM_H_
#define POLICY_REUSE_COMMON_RANDOM_H_

#include <cstdint>
#include <pcg_random.hpp>
#include <random>
#include <string>

#include "absl/status/status.h"

namespace policy_reuse {

// pcg64 itself, plus access to its state for SaveRngState/LoadRngState.
// (Debian's pcg-cpp 0.98.1 cannot print or read pcg64 through its own
// operator<< and >>: they do not compile for a 128-bit state, and its
// 128-bit reader fails on a number that ends the text. Upstream fixed both
// after that release; SaveRngState writes the same text they do.)
class Rng : public pcg64 {
 public:
  using pcg64::pcg64;

 private:
  friend std::string SaveRngState(const Rng& rng);
  friend absl::Status LoadRngState(const std::string& state, Rng& rng);
};

// A generator for `stream` of the experiment seeded with `seed`: a pure
// function of the pair. Distinct pairs give statistically independent
// sequences.
//
// Both halves of pcg64's set-up come from the pair: std::seed_seq (whose
// mixing the C++ standard fixes exactly) turns (seed, stream) into eight
// 32-bit words, four for the 128-bit starting state and four for the 127-bit
// stream selector (the LCG's odd increment). Using `stream` as the selector
// directly would be the obvious choice and a poor one: PCG streams that
// differ only in their increment, from related states, give correlated
// outputs, and our streams are small consecutive integers (2 * run and
// 2 * run + 1) under one seed. Hashed, two pairs share neither a state nor
// an increment except by a 2^-127 chance.
inline Rng MakeRng(uint64_t seed, uint64_t stream) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(stream), static_cast<uint32_t>(stream >> 32),
                    0x9e3779b9u};
  return Rng(seq);
}

// The full state of `rng` as text, and back: a generator restored with
// LoadRngState continues the exact sequence of the one saved. The text is
// pcg-cpp's own form, three decimal numbers separated by single spaces: the
// LCG multiplier (always pcg64's, so the text names its engine), the
// increment and the state. It is written digit by digit, so no locale can
// change it. LoadRngState accepts exactly that form, what SaveRngState
// writes, and answers INVALID_ARGUMENT on anything else: a short, garbled or
// padded state, a number of 2^128 or more, an even increment, another
// engine's state (such as a std::mt19937_64 state from a checkpoint written
// before the engine changed).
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

// The run's random streams: mt19937_64 generators derived from (seed, stream id), and the
// normal draws made from them with fixed_math, so that a draw is the same on every machine
// (the <random> distributions' algorithms are the library's choice, and their log and cos libm's).
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace nlinkrl {

// Stream ids in use: 0 network initialisation, 1 action sampling, 2 minibatch order, 3 hard
// starts (run.hard_starts).
std::mt19937_64 random_stream(std::uint64_t seed, std::uint64_t id);

// SplitMix64's finaliser: a 64-bit mix for deriving seeds (eval_seeds, attempts) by hashing.
inline std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Uniform in [0, 1) from 53 random bits (std::generate_canonical's draw, spelt out).
double uniform01(std::mt19937_64& rng);

// Uniform in [lo, hi): lo + (hi - lo) u.
inline double uniform(std::mt19937_64& rng, double lo, double hi) { return lo + (hi - lo) * uniform01(rng); }

// Uniform integer in [0, n) by rejection (no dependence on the library's distribution code).
std::uint64_t uniform_index(std::mt19937_64& rng, std::uint64_t n);

// Standard normal by Box-Muller with no cached second value: the generator is the whole state.
double standard_normal(std::mt19937_64& rng);

// A generator's whole state as text (the standard's stream format), for resume files; and back:
// UserError "resume state: a random-generator state cannot be read" when the text is not one.
std::string rng_state_text(const std::mt19937_64& rng);
void restore_rng_state(std::mt19937_64& rng, const std::string& text);

}  // namespace nlinkrl

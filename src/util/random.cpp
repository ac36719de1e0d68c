#include "nlinkrl/util/random.hpp"

#include <cmath>
#include <sstream>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {

std::mt19937_64 random_stream(std::uint64_t seed, std::uint64_t id) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(id)};
  return std::mt19937_64(seq);
}

double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

std::uint64_t uniform_index(std::mt19937_64& rng, std::uint64_t n) {
  // Accept draws below the largest multiple of n that fits: every residue equally likely.
  const std::uint64_t limit = n == 0 ? 0 : (~std::uint64_t{0} / n) * n;
  std::uint64_t r;
  do r = rng();
  while (r >= limit);
  return r % n;
}

double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform01(rng), u2 = uniform01(rng);  // u1 in (0, 1]
  return std::sqrt(-2.0 * fixed::log(u1)) * fixed::cos(2.0 * M_PI * u2);
}

std::string rng_state_text(const std::mt19937_64& rng) {
  std::ostringstream s;
  s << rng;
  return s.str();
}

void restore_rng_state(std::mt19937_64& rng, const std::string& text) {
  std::istringstream s(text);
  std::mt19937_64 read;
  s >> read;
  if (!s) throw UserError("resume state: a random-generator state cannot be read");
  rng = read;
}

}  // namespace nlinkrl

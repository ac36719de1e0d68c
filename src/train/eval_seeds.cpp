#include "nlinkrl/train/eval_seeds.hpp"

#include "nlinkrl/util/random.hpp"

namespace nlinkrl {
// Linear in i and set (kept as they were: the recorded tables depend on them); 17 i + 1 stays
// below 999 983 + 7 for the first 58 000 evaluations.
std::uint64_t eval_seed(std::uint64_t seed, int i) { return seed * 1000003ULL + 17ULL * i + 1; }
std::uint64_t reeval_seed(std::uint64_t seed, int set) { return seed * 1000003ULL + 999983ULL * (set + 1) + 7; }

// A hash under its own tag: it meets the linear families above only by a 2^-64 chance.
std::uint64_t confirm_seed(std::uint64_t seed, int i, int j) {
  const std::uint64_t tag = 0x636f6e6669726dULL;  // "confirm"
  return splitmix64(splitmix64(splitmix64(seed ^ tag) + static_cast<std::uint64_t>(i)) + static_cast<std::uint64_t>(j));
}

}  // namespace nlinkrl

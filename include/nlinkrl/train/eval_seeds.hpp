// Which initial states a training's evaluations use: each is a seed for evaluate(), derived
// from the run's seed. The three families are disjoint, so the final policy's re-evaluation
// (reeval) is on states no stopping decision saw.
#pragma once

#include <cstdint>

namespace nlinkrl {

// Evaluation i of a run (the paper's one test set per trigger).
std::uint64_t eval_seed(std::uint64_t seed, int i);
// Fresh set `set` of the final policy (summary.json "reeval").
std::uint64_t reeval_seed(std::uint64_t seed, int set);
// Confirmation set j of evaluation i (eval.confirm_sets).
std::uint64_t confirm_seed(std::uint64_t seed, int i, int j);

}  // namespace nlinkrl

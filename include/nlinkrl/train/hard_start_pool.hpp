// run.hard_starts: the initial states of tests that failed an evaluation or a confirmation set
// (never a final fresh set) become training starts. The pool keeps the last kCapacity of them;
// each copy that was just reset starts from one of them with probability run.hard_starts.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/train/training_component.hpp"

namespace nlinkrl {

class HardStartPool : public TrainingComponent {
 public:
  static constexpr int kCapacity = 64;
  // probability = run.hard_starts (0: off); dim = the state's 2N+2; seed = the run's.
  HardStartPool(double probability, int dim, std::uint64_t seed);

  bool enabled() const { return probability_ > 0; }
  bool empty() const { return pool_.empty(); }
  // The starts of r's failed tests (rows of `starts`; error >= max_test_error or blown up).
  // A test stopped early by a failure elsewhere is not known to fail: it is left out.
  void remember_failures(const EvalResult& r, const Eigen::MatrixXd& starts, double max_test_error);
  // Each copy with done[k] starts, with the probability, from a state of the pool instead (the
  // batch's own draw is made either way, so its stream is unchanged).
  void replay(const std::vector<std::uint8_t>& done, Eigen::MatrixXd& states);
  Eigen::MatrixXd states() const;  // one row per state in the pool

  const char* name() const override { return "hard_starts"; }
  nlohmann::json to_json() const override;  // {"pool": [...], "next": n, "rng": "..."}
  void from_json(const nlohmann::json& j) override;

 private:
  double probability_;
  int dim_;
  std::mt19937_64 rng_;
  std::vector<double> pool_;  // dim_ values per state
  int next_ = 0;              // the slot the next failed start overwrites once the pool is full
};

}  // namespace nlinkrl

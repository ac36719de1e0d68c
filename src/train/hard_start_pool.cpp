#include "nlinkrl/train/hard_start_pool.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

HardStartPool::HardStartPool(double probability, int dim, std::uint64_t seed)
    : probability_(probability), dim_(dim), rng_(random_stream(seed, 3)) {}

void HardStartPool::remember_failures(const EvalResult& r, const Eigen::MatrixXd& starts, double max_test_error) {
  if (!enabled() || r.pass) return;
  const std::size_t D = static_cast<std::size_t>(dim_);
  for (int t = 0; t < r.tests; ++t) {
    const double e = r.errors[t];
    if (std::isnan(e) || e < max_test_error) continue;
    const std::size_t slot = pool_.size() < kCapacity * D ? pool_.size() / D : static_cast<std::size_t>(next_);
    if (slot * D == pool_.size()) pool_.resize(pool_.size() + D);
    else next_ = (next_ + 1) % kCapacity;
    for (std::size_t i = 0; i < D; ++i) pool_[slot * D + i] = starts(t, static_cast<Eigen::Index>(i));
  }
}

void HardStartPool::replay(const std::vector<std::uint8_t>& done, Eigen::MatrixXd& states) {
  if (!enabled() || pool_.empty()) return;
  const std::uint64_t n = pool_.size() / dim_;
  for (Eigen::Index k = 0; k < states.rows(); ++k) {
    if (!done[k] || !(uniform01(rng_) < probability_)) continue;
    const std::uint64_t pick = uniform_index(rng_, n);
    for (int i = 0; i < dim_; ++i) states(k, i) = pool_[pick * dim_ + i];
  }
}

Eigen::MatrixXd HardStartPool::states() const {
  const Eigen::Index n = static_cast<Eigen::Index>(pool_.size()) / dim_;
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(pool_.data(), n, dim_);
}

nlohmann::json HardStartPool::to_json() const { return {{"pool", pool_}, {"next", next_}, {"rng", rng_state_text(rng_)}}; }

void HardStartPool::from_json(const nlohmann::json& j) {
  std::vector<double> pool;
  int next = 0;
  try {
    j.at("pool").get_to(pool);
    j.at("next").get_to(next);
    restore_rng_state(rng_, j.at("rng").get<std::string>());
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("resume state: hard_starts is damaged: {}", e.what()));
  }
  const std::size_t pool_max = static_cast<std::size_t>(kCapacity) * dim_;
  if (pool.size() % dim_ != 0 || pool.size() > pool_max || next < 0 || next >= kCapacity)
    throw UserError("resume state: hard_starts does not fit the run");
  pool_ = std::move(pool);
  next_ = next;
}

}  // namespace nlinkrl

#include "nlinkrl/rl/running_mean_std.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

RunningMeanStd::RunningMeanStd(int dim) : mean_(static_cast<size_t>(dim), 0.0), var_(static_cast<size_t>(dim), 1.0) {}

template <class T>
void RunningMeanStd::update_batch(const T* x, int n) {
  // np.mean and np.var(ddof=0) of the batch, summed in sample order (deterministic).
  const int d = dim();
  std::vector<double>& bm = batch_mean_;  // scratch kept across calls: a rollout step allocates nothing
  std::vector<double>& bv = batch_var_;
  bm.assign(static_cast<size_t>(d), 0.0);
  bv.assign(static_cast<size_t>(d), 0.0);
  for (int j = 0; j < d; ++j) {
    double s = 0;
    for (int i = 0; i < n; ++i) s += static_cast<double>(x[static_cast<size_t>(i) * d + j]);
    bm[j] = s / n;
    double q = 0;
    for (int i = 0; i < n; ++i) {
      const double e = static_cast<double>(x[static_cast<size_t>(i) * d + j]) - bm[j];
      q += e * e;
    }
    bv[j] = q / n;
  }
  update_from_moments(bm, bv, n);
}

template <class T>
void RunningMeanStd::update_one(const T* x) {
  // update_batch for n = 1 with its exact operations left out: the batch mean is the sum 0 + x
  // (divided by 1), the variance 0 + e * e with e = x minus that mean (0, or NaN for a non-finite x),
  // and the multiplications by batch_count = 1 are exact. One copy's rollout step, no scratch.
  const double tot_count = count_ + 1.0;
  for (int j = 0; j < dim(); ++j) {
    const double xj = 0.0 + static_cast<double>(x[j]);  // 0 + x: -0 becomes +0, as in the sum
    const double e = static_cast<double>(x[j]) - xj;
    const double batch_var = 0.0 + e * e;
    const double delta = xj - mean_[j];
    const double new_mean = mean_[j] + delta / tot_count;
    const double m_a = var_[j] * count_;
    const double m_2 = m_a + batch_var + delta * delta * count_ / tot_count;
    mean_[j] = new_mean;
    var_[j] = m_2 / tot_count;
  }
  count_ = 1.0 + count_;
}

void RunningMeanStd::update(const float* x, int n) { n == 1 ? update_one(x) : update_batch(x, n); }
void RunningMeanStd::update(const double* x, int n) { n == 1 ? update_one(x) : update_batch(x, n); }

void RunningMeanStd::update_from_moments(const std::vector<double>& batch_mean, const std::vector<double>& batch_var,
                                         double batch_count) {
  const double tot_count = count_ + batch_count;
  for (int j = 0; j < dim(); ++j) {
    const double delta = batch_mean[j] - mean_[j];
    const double new_mean = mean_[j] + delta * batch_count / tot_count;
    const double m_a = var_[j] * count_;
    const double m_b = batch_var[j] * batch_count;
    const double m_2 = m_a + m_b + delta * delta * count_ * batch_count / (count_ + batch_count);
    mean_[j] = new_mean;
    var_[j] = m_2 / (count_ + batch_count);
  }
  count_ = batch_count + count_;
}

nlohmann::json RunningMeanStd::to_json() const { return {{"mean", mean_}, {"var", var_}, {"count", count_}}; }

RunningMeanStd RunningMeanStd::from_json(const nlohmann::json& j, int dim, const std::string& what) {
  RunningMeanStd r(dim);
  try {
    j.at("mean").get_to(r.mean_);
    j.at("var").get_to(r.var_);
    j.at("count").get_to(r.count_);
  } catch (const nlohmann::json::exception&) {
    throw UserError(fmt::format("{}: missing or mistyped mean, var or count", what));
  }
  if (r.dim() != dim || r.var_.size() != r.mean_.size())
    throw UserError(fmt::format("{}: {} means and {} variances, {} expected", what, r.mean_.size(), r.var_.size(), dim));
  for (int i = 0; i < dim; ++i)
    if (!std::isfinite(r.mean_[i]) || !std::isfinite(r.var_[i]) || r.var_[i] < 0)
      throw UserError(fmt::format("{}: component {} has mean {} and variance {}", what, i, r.mean_[i], r.var_[i]));
  if (!std::isfinite(r.count_) || !(r.count_ > 0)) throw UserError(fmt::format("{}: count {} is not > 0", what, r.count_));
  return r;
}

}  // namespace nlinkrl

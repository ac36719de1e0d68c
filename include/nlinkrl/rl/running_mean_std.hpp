// Running mean and variance of a stream of vectors, merged batch by batch with the parallel
// algorithm (Chan et al.), exactly as Stable-Baselines3's RunningMeanStd: mean 0, var 1 and a
// count of epsilon = 1e-4 before any data, population variance of each batch, float64 state.
#pragma once

#include <vector>

#include <nlohmann/json.hpp>

namespace nlinkrl {

// VecNormalize's defaults, shared by the observation normaliser and the reward scaler.
struct VecNormalizeDefaults {
  static constexpr double kEpsilon = 1e-8;  // added to the variance before its square root
  static constexpr double kClip = 10.0;     // clip_obs and clip_reward
};

class RunningMeanStd {
 public:
  static constexpr double kInitialCount = 1e-4;  // SB3's epsilon: "helps with arithmetic issues"

  explicit RunningMeanStd(int dim);

  // n samples of dim values, sample i at x[i * dim .. i * dim + dim - 1] (Eigen's columns).
  void update(const float* x, int n);
  void update(const double* x, int n);
  // SB3's update_from_moments, the same operations in the same order.
  void update_from_moments(const std::vector<double>& batch_mean, const std::vector<double>& batch_var,
                           double batch_count);

  int dim() const { return static_cast<int>(mean_.size()); }
  const std::vector<double>& mean() const { return mean_; }
  const std::vector<double>& var() const { return var_; }
  double count() const { return count_; }

  nlohmann::json to_json() const;  // {"mean": [...], "var": [...], "count": c}
  // The inverse; UserError naming `what` if a field is missing, of the wrong size, not finite,
  // a variance is negative or the count is not positive.
  static RunningMeanStd from_json(const nlohmann::json& j, int dim, const std::string& what);

 private:
  template <class T>
  void update_batch(const T* x, int n);
  template <class T>
  void update_one(const T* x);  // update_batch(x, 1), bit for bit, without its scratch

  std::vector<double> mean_, var_;
  double count_ = kInitialCount;
  std::vector<double> batch_mean_, batch_var_;  // update()'s scratch, not part of the state
};

}  // namespace nlinkrl

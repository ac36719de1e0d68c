#include "nlinkrl/eval/sensor_actuator.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

bool SensorActuator::noisy() const {
  return std::any_of(noise.begin(), noise.end(), [](double s) { return s > 0; });
}

double SensorActuator::sigma(int i) const {
  if (noise.empty()) return 0.0;
  return noise.size() == 1 ? noise[0] : noise.at(static_cast<size_t>(i));
}

void SensorActuator::validate(int state_dim) const {
  if (!noise.empty() && noise.size() != 1 && static_cast<int>(noise.size()) != state_dim)
    throw UserError(fmt::format("--obs-noise needs one sigma or {} (one per state component), got {}", state_dim,
                                noise.size()));
  for (const double s : noise)
    if (!std::isfinite(s) || s < 0) throw UserError(fmt::format("--obs-noise: sigma must be finite and >= 0, got {:g}", s));
  if (!std::isfinite(quantum) || quantum < 0)
    throw UserError(fmt::format("--obs-quantum must be finite and >= 0 (0: off), got {:g}", quantum));
  if (delay < 0 || delay > kMaxDelay)
    throw UserError(fmt::format("--delay must be in 0..{} control periods, got {}", kMaxDelay, delay));
  if (!std::isfinite(lag) || lag < 0)
    throw UserError(fmt::format("--actuator-lag must be finite and >= 0 s (0: off), got {:g}", lag));
}

std::string SensorActuator::describe(double dt) const {
  if (!active()) return "off";
  std::string s;
  auto add = [&s](const std::string& part) { s += (s.empty() ? "" : ", ") + part; };
  if (noisy()) {
    std::string list;
    for (const double v : noise) list += (list.empty() ? "" : ",") + fmt::format("{:g}", v);
    add("noise sigma " + list);
  }
  if (quantum > 0) add(fmt::format("quantum {:g}", quantum));
  if (delay > 0) add(fmt::format("delay {} ({:g} ms)", delay, delay * dt * 1000));
  if (lag > 0) add(fmt::format("actuator lag {:g} s", lag));
  return s;
}

nlohmann::json SensorActuator::to_json() const {
  nlohmann::json sig = nlohmann::json::array();
  for (const double v : noise) sig.push_back(v);
  return {{"obs_noise", sig}, {"obs_quantum", quantum}, {"delay", delay}, {"actuator_lag", lag}};
}

std::uint64_t sensor_noise_stream(std::uint64_t test) { return splitmix64(0x5e4503ULL ^ splitmix64(test)); }

SensorActuatorBatch::SensorActuatorBatch(const SensorActuator& sa, int state_dim, int rows, double dt)
    : sa_(sa), dim_(state_dim), rows_(rows) {
  sa_.validate(state_dim);
  alpha_ = sa_.lag > 0 ? std::min(1.0, dt / sa_.lag) : 1.0;
  for (int i = 0; i < dim_; ++i) sigma_.push_back(sa_.sigma(i));
  if (sa_.noisy()) rng_.resize(rows_);
  observed_.resize(rows_, dim_);
  line_ = Eigen::MatrixXd::Zero(rows_, sa_.delay);
  applied_ = Eigen::VectorXd::Zero(rows_);
}

void SensorActuatorBatch::start(int k, std::uint64_t seed, std::uint64_t test) {
  if (!rng_.empty()) rng_[k] = random_stream(seed, sensor_noise_stream(test));
  line_.row(k).setZero();
  applied_[k] = 0.0;
}

const Eigen::MatrixXd& SensorActuatorBatch::observe(const Eigen::MatrixXd& states) {
  observed_ = states;
  if (!rng_.empty())
    for (int k = 0; k < rows_; ++k)
      for (int i = 0; i < dim_; ++i) {
        const double z = standard_normal(rng_[k]);  // drawn for every component: the stream's order is fixed
        if (sigma_[i] > 0) observed_(k, i) += sigma_[i] * z;
      }
  if (sa_.quantum > 0) {
    const double q = sa_.quantum;
    for (int c = 0; c < dim_; ++c)
      for (int k = 0; k < rows_; ++k) observed_(k, c) = q * std::round(observed_(k, c) / q);
  }
  return observed_;
}

const Eigen::VectorXd& SensorActuatorBatch::actuate(const Eigen::VectorXd& command) {
  for (int k = 0; k < rows_; ++k) {
    double delayed = command[k];
    if (sa_.delay > 0) {
      delayed = line_(k, head_);
      line_(k, head_) = command[k];
    }
    applied_[k] = alpha_ == 1.0 ? delayed : applied_[k] + alpha_ * (delayed - applied_[k]);
  }
  if (sa_.delay > 0) head_ = (head_ + 1) % sa_.delay;
  return applied_;
}

void SensorActuatorBatch::keep_rows(const std::vector<int>& keep) {
  const int n = static_cast<int>(keep.size());
  for (int j = 0; j < n; ++j) {
    const int k = keep[j];
    if (k == j) continue;
    if (!rng_.empty()) rng_[j] = rng_[k];
    line_.row(j) = line_.row(k);
    applied_[j] = applied_[k];
  }
  if (!rng_.empty()) rng_.resize(n);
  line_.conservativeResize(n, Eigen::NoChange);
  applied_.conservativeResize(n);
  observed_.resize(n, dim_);
  rows_ = n;
}

}  // namespace nlinkrl

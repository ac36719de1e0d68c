// Sensors and actuator between a controller and the simulated cart (issue 36, item 2): what a
// real cart adds to the model. Per control period h:
//   observed = quantise(state + noise)    noise ~ N(0, sigma_i^2) per component i; quantise
//                                          rounds to the nearest multiple of `quantum`
//   command  = controller(observed)
//   delayed  = command of d periods ago    (0 N for the first d periods)
//   applied += min(1, h / tau) (delayed - applied)   (first-order lag; tau = 0: applied = delayed)
// and the plant integrates one period under `applied`. With everything off (the default) the
// controller sees the state itself and the plant gets its command: every evaluation is what
// it was before these existed, bit for bit.
//
// The noise of a test comes from its own stream, random_stream(seed, sensor_noise_stream(test)),
// one standard_normal per component per step in component order, so an evaluation is a function
// of its seed and a test's noise does not depend on the batch it runs in.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace nlinkrl {

struct SensorActuator {
  static constexpr int kMaxDelay = 3;
  // Gaussian sigma of the observation noise, in the state's units: empty = none, one value =
  // the same for every component, else one per component (2N+2, the state's order).
  std::vector<double> noise;
  double quantum = 0;  // observed state rounded to multiples of this (e.g. 2 pi / 4096); 0 = off
  int delay = 0;       // actuation delay in control periods, 0..kMaxDelay
  double lag = 0;      // actuator time constant tau [s]; 0 = off

  bool noisy() const;
  bool active() const { return noisy() || quantum > 0 || delay > 0 || lag > 0; }
  // sigma of component i (0 when there is no noise).
  double sigma(int i) const;
  // One-line UserError for sigma < 0, a list of the wrong length, quantum < 0, delay outside
  // 0..3, tau < 0, or a non-finite value; `state_dim` is 2N+2.
  void validate(int state_dim) const;
  // "off", or e.g. "noise sigma 0.001, delay 2 (40 ms)".
  std::string describe(double dt) const;
  // {"obs_noise": [..], "obs_quantum": q, "delay": d, "actuator_lag": tau} (what the flags set).
  nlohmann::json to_json() const;
};

// The stream id of test `test`'s noise (used with the evaluation's seed).
std::uint64_t sensor_noise_stream(std::uint64_t test);

// The per-row state of a batch of tests: noise streams, delay lines and actuator outputs.
class SensorActuatorBatch {
 public:
  SensorActuatorBatch(const SensorActuator& sa, int state_dim, int rows, double dt);
  // Row k starts a test: 0 N in the delay line and at the actuator, noise from
  // random_stream(seed, sensor_noise_stream(test)).
  void start(int k, std::uint64_t seed, std::uint64_t test);
  // What the controller sees of `states` (rows x state_dim); draws the noise of every row.
  const Eigen::MatrixXd& observe(const Eigen::MatrixXd& states);
  // The forces the plant gets for the controller's `command` (one per row); advances the delay
  // line and the actuator by one period.
  const Eigen::VectorXd& actuate(const Eigen::VectorXd& command);
  // Keeps rows keep[0] < keep[1] < ... as rows 0, 1, ... (a compacted batch).
  void keep_rows(const std::vector<int>& keep);
  int rows() const { return rows_; }

 private:
  SensorActuator sa_;
  int dim_, rows_;
  double alpha_;                       // h / tau, at most 1; 1 without lag
  std::vector<double> sigma_;          // per component
  std::vector<std::mt19937_64> rng_;   // per row (only with noise)
  Eigen::MatrixXd observed_;
  Eigen::MatrixXd line_;               // rows x delay: the commands not applied yet
  int head_ = 0;                       // line_'s oldest column
  Eigen::VectorXd applied_;
};

}  // namespace nlinkrl

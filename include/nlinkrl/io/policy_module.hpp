// What a policy file's TorchScript module computes, as plain data: the trained actor
// (rl/actor_export.hpp builds it) or an LQR gain (io/lqr_policy.hpp). The LibTorch plugin
// (io/torch_plugin.hpp) turns it into the module, so no code outside the plugin needs LibTorch.
#pragma once

#include <cstdint>
#include <vector>

#include "nlinkrl/util/activation.hpp"

namespace nlinkrl {

struct PolicyModuleSpec {
  enum class Kind { kActor, kLqr };
  struct Layer {
    std::int64_t rows = 0, cols = 0;
    std::vector<float> weight;  // rows x cols, row-major
    std::vector<float> bias;    // rows
  };
  Kind kind = Kind::kActor;
  double force_max = 0;
  // kActor: w0,b0 .. wL,bL, `activation` between them; clamp (continuous) or argmax (discrete) head.
  std::vector<Layer> layers;
  Activation activation = Activation::kTanh;
  bool discrete = false;
  // A folded observation normaliser (float64 obs_mean, obs_std); both empty without one.
  std::vector<double> obs_mean, obs_std;
  // kLqr: the gain K (1 x D), stored as float.
  std::vector<double> gain;
};

}  // namespace nlinkrl

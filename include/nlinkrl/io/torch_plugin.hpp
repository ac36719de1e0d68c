// LibTorch behind a small interface: libnlinkrl_torch.so (src/torch/), opened with dlopen on
// first use, holds everything that includes LibTorch - writing TorchScript policy files,
// loading files the native reader (io/policy_archive.hpp) does not recognise, the autograd
// backend (ppo.backend = "torch") and the check of the fast path against the module. The
// executable and the Python module do not link LibTorch, so a process that never needs it
// never pays its start-up (~0.5 s, 160 MB). Only plain data crosses the interface.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/mlp_controller.hpp"
#include "nlinkrl/io/policy_module.hpp"

namespace nlinkrl {

// A policy file as LibTorch loaded it (validated as nlinkrl always validated policy files).
class TorchPolicy {
 public:
  virtual ~TorchPolicy() = default;
  virtual const std::string& meta_json() const = 0;
  // The fast path when the module is an nlinkrl one and agrees with it on a probe batch
  // (`want_fast`), else the module itself (cloned when `clone`: one per thread).
  struct Choice {
    std::unique_ptr<Controller> controller;
    bool fast = false;
    std::string description;
  };
  virtual Choice controller(bool want_fast, bool clone) = 0;
  // The fast path's network alone, or nullptr with the reason in *why_not.
  virtual std::unique_ptr<MlpController> mlp(std::string* why_not) = 0;
};

// One minibatch of the PPO loss for LibTorch's autograd: the flat parameters with their layout
// (as rl/actor_critic lays them out) and the PPO terms that enter the loss.
struct AutogradBatch {
  struct Layer {
    std::int64_t offset, rows, cols;
  };
  const float* params = nullptr;
  std::int64_t n_params = 0;
  std::vector<Layer> actor, critic;
  std::int64_t log_std_offset = -1;  // continuous only
  bool discrete = false;
  Activation activation = Activation::kTanh;
  int batch = 0, obs_dim = 0;
  const float* obs = nullptr;  // obs_dim x batch, column-major
  const float *actions = nullptr, *old_log_prob = nullptr, *advantages = nullptr, *returns = nullptr;
  double clip_range = 0.2, ent_coef = 0, vf_coef = 0.5;
  bool normalize_advantage = true;
};
struct AutogradResult {
  std::vector<float> grad;  // n_params
  double loss = 0, policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
};

class TorchPlugin {
 public:
  virtual ~TorchPlugin() = default;
  // A policy file's bytes (TorchScript zip with meta.json); UserError when it cannot be serialised.
  virtual std::string policy_bytes(const PolicyModuleSpec& spec, const std::string& meta_json) = 0;
  // Loads the file `path` (or, when `bytes` is given, those bytes under that name).
  virtual std::unique_ptr<TorchPolicy> open(const std::string& path, const std::string* bytes) = 0;
  virtual void autograd(const AutogradBatch& batch, AutogradResult& out) = 0;
  virtual void set_threads(int threads) = 0;
};

// The plugin, loaded on first call (thread-safe): beside this binary, or $NLINKRL_TORCH_PLUGIN.
// A missing or broken plugin (or LibTorch) is a UserError of one line naming the problem.
TorchPlugin& torch_plugin();
// Starts loading the plugin in a background thread (a training, which will write its policy);
// torch_plugin() then waits for it. Safe to call more than once.
void preload_torch_plugin();
// True once the plugin is loaded.
bool torch_plugin_loaded();
// Runs `task` (which must not throw) once the plugin is loaded: while a preload is under way,
// queued and run by the loading thread in the order given; otherwise here and now.
void after_torch_plugin_load(std::function<void()> task);
// Waits until the preload and every task queued for it are done (not from such a task).
void wait_for_torch_plugin_tasks();

// The plugin's one exported symbol (extern "C"): its TorchPlugin, or null for another interface version.
using TorchPluginEntry = TorchPlugin* (*)(int interface_version);
inline constexpr int kTorchPluginInterface = 1;
inline constexpr const char* kTorchPluginSymbol = "nlinkrl_torch_plugin";

}  // namespace nlinkrl

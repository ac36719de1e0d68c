// libnlinkrl_torch.so's entry point: the TorchPlugin of io/torch_plugin.hpp on LibTorch.
#include <torch/utils.h>

#include "nlinkrl/io/torch_plugin.hpp"
#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {
namespace {

class LoadedScript : public TorchPolicy {
 public:
  explicit LoadedScript(ScriptPolicy p) : policy_(std::move(p)), meta_(policy_.meta.dump()) {}
  const std::string& meta_json() const override { return meta_; }
  Choice controller(bool want_fast, bool clone) override {
    PolicyController pc =
        make_policy_controller(policy_, want_fast ? ForwardPath::kFast : ForwardPath::kTorchScript, clone);
    return {std::move(pc.controller), pc.path == ForwardPath::kFast, std::move(pc.description)};
  }
  std::unique_ptr<MlpController> mlp(std::string* why_not) override { return extract_mlp(policy_, why_not); }

 private:
  ScriptPolicy policy_;
  std::string meta_;
};

class Plugin : public TorchPlugin {
 public:
  std::string policy_bytes(const PolicyModuleSpec& spec, const std::string& meta_json) override {
    return script_bytes(script_module(spec), meta_json);
  }
  std::unique_ptr<TorchPolicy> open(const std::string& path, const std::string* bytes) override {
    return std::make_unique<LoadedScript>(load_script_policy(path, bytes));
  }
  void autograd(const AutogradBatch& batch, AutogradResult& out) override { autograd_minibatch(batch, out); }
  void set_threads(int threads) override {
    torch::set_num_threads(threads);
    // Inter-op threads can be set once per process, before any parallel work.
    static bool interop_set = false;
    if (!interop_set) {
      interop_set = true;
      try {
        torch::set_num_interop_threads(1);
      } catch (const c10::Error&) {
      }
    }
  }
};

}  // namespace
}  // namespace nlinkrl

extern "C" __attribute__((visibility("default"))) nlinkrl::TorchPlugin* nlinkrl_torch_plugin(int interface_version) {
  static nlinkrl::Plugin plugin;
  return interface_version == nlinkrl::kTorchPluginInterface ? &plugin : nullptr;
}

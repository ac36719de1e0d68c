#include "nlinkrl/io/policy_controller.hpp"

#include "nlinkrl/io/native_policy.hpp"

namespace nlinkrl {

std::unique_ptr<MlpController> extract_mlp(const LoadedPolicy& policy, std::string* why_not) {
  if (policy.fast) return std::make_unique<MlpController>(*policy.fast);
  return policy.torch_policy().mlp(why_not);
}

PolicyController make_policy_controller(const LoadedPolicy& policy, ForwardPath want, bool clone_module) {
  PolicyController pc;
  if (want == ForwardPath::kFast && policy.fast) {
    pc.controller = std::make_unique<MlpController>(*policy.fast);
    pc.path = ForwardPath::kFast;
    pc.description = fast_path_description(*policy.fast, policy.meta.value("kind", "?"));
    return pc;
  }
  TorchPolicy::Choice c = policy.torch_policy().controller(want == ForwardPath::kFast, clone_module);
  pc.controller = std::move(c.controller);
  pc.path = c.fast ? ForwardPath::kFast : ForwardPath::kTorchScript;
  pc.description = std::move(c.description);
  return pc;
}

}  // namespace nlinkrl

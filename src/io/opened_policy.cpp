#include "nlinkrl/io/opened_policy.hpp"

#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"

namespace nlinkrl {

OpenedPolicy open_policy(const std::string& path, bool torchscript) {
  const LoadedPolicy loaded = load_policy(path);
  OpenedPolicy out;
  out.model = model_options_from_meta(loaded.meta);
  out.task = task_from_meta(loaded.meta);
  PendulumModel check(out.model, out.task);  // bad metadata fails here, not at first use
  require_links(loaded, check.links());
  PolicyController pc = make_policy_controller(loaded, torchscript ? ForwardPath::kTorchScript : ForwardPath::kFast);
  out.controller = std::move(pc.controller);
  out.fast = pc.path == ForwardPath::kFast;
  out.description = pc.description;
  out.meta_json = loaded.meta.dump();
  return out;
}

}  // namespace nlinkrl

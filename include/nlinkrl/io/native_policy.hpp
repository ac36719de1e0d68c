// nlinkrl's own policy files read without LibTorch: the metadata, the tensors, and the
// module's TorchScript code compared with the text LibTorch prints for the module nlinkrl
// writes. A file whose code is that text computes exactly the fast path's function, so no
// probe against the module is needed; any other file goes to LibTorch (io/torch_plugin.hpp).
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "nlinkrl/eval/mlp_controller.hpp"
#include "nlinkrl/io/policy_module.hpp"

namespace nlinkrl {

struct NativePolicy {
  nlohmann::json meta;                        // checked (parse_policy_meta)
  std::shared_ptr<const MlpController> fast;  // null: not recognised, see why_not
  std::string why_not;
};
// `bytes` of the policy file `path`. UserError (one line) when the file is damaged: not a
// zip archive, no meta.json, bad metadata, a truncated tensor record, non-finite weights, a
// network that does not fit its metadata. A file that is fine but not nlinkrl's own comes
// back without `fast`.
NativePolicy read_native_policy(std::string bytes, const std::string& path);

// The fast path of a module nlinkrl builds (the LQR reference of `robustness`).
MlpController mlp_of(const PolicyModuleSpec& module);
// "forward: Eigen fast path (ppo 6-64-64-1, normalised inputs)", the log's line.
std::string fast_path_description(const MlpController& fast, const std::string& kind);

}  // namespace nlinkrl

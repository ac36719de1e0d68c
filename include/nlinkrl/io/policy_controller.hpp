// The Controller for a loaded policy file: the Eigen fast path (MlpController) when the file
// is one of ours - read natively (io/native_policy.hpp), or opened by LibTorch and its forces
// agree with the module's on a probe batch; otherwise the TorchScript module itself (any
// other file keeps working, only slower).
#pragma once

#include <memory>
#include <string>

#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/mlp_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"

namespace nlinkrl {

enum class ForwardPath { kFast, kTorchScript };

// The weights of an nlinkrl policy as an MlpController, or nullptr (with the reason in
// *why_not) when the file is not recognised or its module computes something else.
std::unique_ptr<MlpController> extract_mlp(const LoadedPolicy& policy, std::string* why_not = nullptr);

struct PolicyController {
  std::unique_ptr<Controller> controller;
  ForwardPath path = ForwardPath::kTorchScript;
  std::string description;  // one line for the log: which path and why
};

// One controller for one thread. `want` = kTorchScript forces the module (for checks and
// timing; it loads LibTorch); kFast falls back to it when the file is not recognised. The
// module is cloned when `clone_module` (every thread needs its own copy).
PolicyController make_policy_controller(const LoadedPolicy& policy, ForwardPath want, bool clone_module = false);

}  // namespace nlinkrl

// Policy files through LibTorch (inside the plugin, and for tests): the TorchScript module of a
// PolicyModuleSpec, writing it, loading any TorchScript policy file with the checks nlinkrl
// always made, its module as a Controller, and the fast path checked against the module.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>
#include <torch/script.h>

#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/mlp_controller.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_module.hpp"

namespace nlinkrl {

// "NlinkrlActor": forward = clamp(mlp(x), -1, 1) * force_max (or argmax), a folded normaliser
// first; "NlinkrlLqr": clamp(-(states gain'), +-force_max). For the classic shape exactly the
// text it always had (the text is part of policy.pt's bytes).
torch::jit::Module script_module(const PolicyModuleSpec& spec);
// The file's bytes: module + meta.json (UserError when LibTorch cannot serialise it).
std::string script_bytes(const torch::jit::Module& module, const std::string& meta_text);
// Writes module + meta.json atomically (tests: a module made or edited by hand).
void save_policy(const std::string& path, const torch::jit::Module& module, const nlohmann::json& meta);

struct ScriptPolicy {
  torch::jit::Module module;
  nlohmann::json meta;
};
// Throws UserError with one line naming the problem: missing, truncated/corrupt, no meta,
// a module that does not map the metadata's states to forces. `bytes`: the file's contents.
ScriptPolicy load_script_policy(const std::string& path, const std::string* bytes = nullptr);

inline void require_links(const ScriptPolicy& policy, int links) { require_links(policy.meta, links); }

// A loaded policy as a Controller (the profiling executor is switched off: small graphs).
class TorchScriptController : public Controller {
 public:
  explicit TorchScriptController(torch::jit::Module module);
  explicit TorchScriptController(const PolicyModuleSpec& spec) : TorchScriptController(script_module(spec)) {}
  void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) override;

 private:
  torch::jit::Module module_;
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows_;
};

// The weights of an nlinkrl module as an MlpController, or nullptr (with the reason in
// *why_not) when the module is not recognised or computes something else on a probe batch.
std::unique_ptr<MlpController> extract_mlp(const ScriptPolicy& policy, std::string* why_not = nullptr);
// As io's make_policy_controller, for a module LibTorch loaded.
PolicyController make_policy_controller(const ScriptPolicy& policy, ForwardPath want, bool clone_module = false);

}  // namespace nlinkrl

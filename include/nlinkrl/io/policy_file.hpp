// Policy files: TorchScript modules whose forward(states[B, 2N+2]) -> force[B, 1] (newtons,
// within +-f_cart), carrying their metadata as the extra file "meta.json" (links, model
// parameters, task, action scheme, timesteps, seed, version). Python's torch.jit.load reads
// them unchanged: tools/check_torchscript.py. nlinkrl's own files are read natively
// (io/policy_archive.hpp); LibTorch (io/torch_plugin.hpp) writes them and reads any other.
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/mlp_controller.hpp"
#include "nlinkrl/eval/test_error.hpp"
#include "nlinkrl/io/policy_module.hpp"
#include "nlinkrl/io/torch_plugin.hpp"

namespace nlinkrl {

inline constexpr const char* kPolicyFormat = "nlinkrl-policy";
// Version 2 adds the model's friction_law, integrator and rho_inf; a file is written with the
// lowest version that can simulate its model (1 for the defaults), so a reader of version 1
// refuses a file it would evaluate under the wrong law or integrator.
inline constexpr int kPolicyFormatVersion = 2;

// meta.json for a controller of `model`: kind ("ppo", "lqr", ...), action scheme, extras.
// "task" holds the model's task and n_test, the tests `eval` runs by default (0: the paper's
// for N); a training adds its n_learn there, as the paper's task rows have both.
nlohmann::json policy_meta(const PendulumModel& model, const std::string& kind, const std::string& action,
                           int n_test = 0);
// The model (and task) a policy was made for; throws UserError on missing or bad fields.
PendulumModel model_from_meta(const nlohmann::json& meta);
ModelOptions model_options_from_meta(const nlohmann::json& meta);
TaskParams task_from_meta(const nlohmann::json& meta);
// meta "task" n_test (range-checked), the paper's for N when absent.
int n_test_from_meta(const nlohmann::json& meta);
// The test-error criterion a policy was trained or made for (meta "test_error"). Files
// written before the choice existed have none: nullopt. UserError on a bad value.
void record_test_error(nlohmann::json& meta, TestError criterion);
std::optional<TestError> test_error_from_meta(const nlohmann::json& meta);

// Writes module + meta.json atomically (temporary name, then rename); LibTorch serialises it.
void save_policy(const std::string& path, const PolicyModuleSpec& module, const nlohmann::json& meta);

// A policy file, opened. nlinkrl's own files (its NlinkrlActor / NlinkrlLqr modules, read
// natively) carry their fast path; any other file is opened by LibTorch at once (`torch`).
struct LoadedPolicy {
  nlohmann::json meta;
  std::string path;
  std::shared_ptr<const MlpController> fast;  // null: not recognised (why_not_fast says why)
  std::string why_not_fast;
  std::shared_ptr<const PolicyModuleSpec> spec;  // a policy built in memory (in_memory_policy)
  // The file as LibTorch opened it: at load for a file the native reader does not
  // recognise, else on first need (--torchscript, a check).
  struct Torch {
    std::mutex mutex;
    std::unique_ptr<TorchPolicy> policy;
  };
  std::shared_ptr<Torch> torch = std::make_shared<Torch>();
  TorchPolicy& torch_policy() const;
};
// Throws UserError with one line naming the problem: missing, truncated/corrupt, no meta.
LoadedPolicy load_policy(const std::string& path);
// A policy that was never written (robustness's LQR reference), as if loaded from its file.
LoadedPolicy in_memory_policy(const PolicyModuleSpec& module, const nlohmann::json& meta);
// The meta.json text of the policy file `path` (named in errors), checked as load_policy does:
// a JSON object, nlinkrl's format and a readable version, a valid model, task and test_error.
nlohmann::json parse_policy_meta(const std::string& text, const std::string& path);

// UserError unless the policy's metadata (its model.links, type- and range-checked) is for N links.
void require_links(const LoadedPolicy& policy, int links);
void require_links(const nlohmann::json& meta, int links);

}  // namespace nlinkrl

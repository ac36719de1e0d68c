// A policy file opened for the Python module: its controller (Eigen fast path, TorchScript
// fallback through LibTorch's plugin), the system it was made for, and its metadata as JSON text.
#pragma once

#include <memory>
#include <string>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/controller.hpp"

namespace nlinkrl {

struct OpenedPolicy {
  std::unique_ptr<Controller> controller;
  bool fast = false;         // the Eigen forward (else the TorchScript module)
  std::string description;   // one line: which path and why
  std::string meta_json;     // meta.json as stored
  ModelOptions model;        // the system of its metadata
  TaskParams task;
};

// UserError (one line) when the file is missing, not a policy, or has bad metadata.
// `torchscript` forces the module even for nlinkrl files (for checks).
OpenedPolicy open_policy(const std::string& path, bool torchscript = false);

}  // namespace nlinkrl

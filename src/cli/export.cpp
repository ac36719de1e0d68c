// nlinkrl export: a policy file for deployment, as one C99 header (eval/c_export) or as ONNX
// (tools/export_onnx.py through Debian's python3-torch and python3-onnx).
#include <cstdio>
#include <filesystem>
#include <memory>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/eval/c_export.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/threads.hpp"

namespace nlinkrl::cli {
namespace {

namespace fs = std::filesystem;

struct ExportFlags {
  std::string policy, format = "c", out, script;
  int opset = 13;
};

int export_c(const ExportFlags& f, const LoadedPolicy& loaded) {
  std::string why;
  const auto fast = extract_mlp(loaded, &why);
  if (!fast)
    throw UserError(fmt::format("{}: cannot export as C: not an nlinkrl PPO or LQR network ({})", f.policy, why));
  const PendulumModel model = model_from_meta(loaded.meta);
  CHeaderInfo info;
  info.source = fs::path(f.policy).filename().string();
  info.system = model.describe();
  info.kind = loaded.meta.value("kind", "");
  info.action = loaded.meta.value("action", "");
  info.state_names = model.state_names();
  info.force_max = model.task().force_max;
  const std::string text = c_header(*fast, info);
  write_file_atomic(f.out, text);
  std::string shape = std::to_string(fast->inputs());
  for (const auto& l : fast->layers()) shape += "-" + std::to_string(l.weight.rows());
  fmt::print("{}: {} {} ({}{}) -> {} ({} bytes): nlinkrl_policy(), nlinkrl_policy_f()\n", f.policy, info.kind,
             info.action, shape, fast->input_norm() ? ", normalised inputs" : "", f.out, text.size());
  return 0;
}

int export_onnx(const ExportFlags& f) {
  const std::string script = find_tool_script(f.script, "NLINKRL_EXPORT_ONNX", "export_onnx.py");
  if (script.empty()) throw UserError("--format onnx needs tools/export_onnx.py, which was not found");
  if (f.opset < 13 || f.opset > 17) throw UserError(fmt::format("--opset must be in 13..17, got {}", f.opset));
  // The script writes a temporary file beside --out, which is renamed over it only when
  // onnx.checker has passed it: a failed export leaves --out as it was.
  const std::string tmp = temporary_path_for(f.out);
  const ScriptResult r = run_python_script(script, {f.policy, "--out", tmp, "--opset", std::to_string(f.opset)});
  if (r.exit_code != 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw UserError(r.error_line(script));
  }
  rename_over(tmp, f.out);
  std::string said = r.output;  // the script names the temporary file: name --out instead
  for (size_t at; (at = said.find(tmp)) != std::string::npos;) said.replace(at, tmp.size(), f.out);
  std::fwrite(said.data(), 1, said.size(), stdout);
  return 0;
}

int run_export(const ExportFlags& f) {
  use_threads(1);
  if (f.out.empty()) throw UserError("--out is required (e.g. --out policy.h)");
  const LoadedPolicy loaded = load_policy(f.policy);  // a missing or corrupt file: one line
  {  // --out must be writable before any work: its folder exists and is a folder
    const fs::path parent = fs::path(f.out).parent_path();
    std::error_code ec;
    if (!parent.empty() && !fs::is_directory(parent, ec))
      throw UserError(fmt::format("--out: folder '{}' does not exist", parent.string()));
    if (fs::is_directory(f.out, ec)) throw UserError(fmt::format("--out: '{}' is a folder", f.out));
  }
  return f.format == "c" ? export_c(f, loaded) : export_onnx(f);
}

}  // namespace

void add_export(CLI::App& root, Runner& run) {
  auto f = std::make_shared<ExportFlags>();
  auto* app = root.add_subcommand(
      "export", "write a policy file for deployment: a self-contained C99 header, or an ONNX model");
  app->add_option("policy", f->policy, "policy file (a PPO policy.pt or an lqr.pt)")->required();
  app->add_option("--format", f->format,
                  "c: one C99 header (nlinkrl_policy() in double, nlinkrl_policy_f() in float; only <math.h>); "
                  "onnx: an ONNX model with a dynamic batch axis (needs python3-torch and python3-onnx)")
      ->check(CLI::IsMember({"c", "onnx"}))
      ->capture_default_str();
  app->add_option("--out", f->out, "file to write (policy.h, policy.onnx), atomically")->required();
  app->add_option("--opset", f->opset, "ONNX opset version (13..17)")->capture_default_str();
  app->add_option("--onnx-script", f->script, "ONNX export script (default tools/export_onnx.py)");
  app->callback([f, &run] { run = [f] { return run_export(*f); }; });
}

}  // namespace nlinkrl::cli

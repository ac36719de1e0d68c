#include "nlinkrl/io/checkpoint_manager.hpp"

#include <algorithm>
#include <mutex>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>

#include <fmt/format.h>

#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/io/torch_plugin.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {

namespace fs = std::filesystem;

nlohmann::json RunCounters::to_json() const {
  return {{"timesteps", timesteps}, {"rollouts", rollouts}, {"evaluations", evaluations}, {"last_loss", last_loss},
          {"has_loss", has_loss}, {"success", success}, {"wall_s", wall_s}};
}

RunCounters RunCounters::from_json(const nlohmann::json& j) {
  RunCounters c;
  try {
    c.timesteps = json_integer_as<decltype(c.timesteps)>(j.at("timesteps"), "resume state timesteps");
    c.rollouts = json_integer_as<decltype(c.rollouts)>(j.at("rollouts"), "resume state rollouts");
    c.evaluations = json_integer_as<decltype(c.evaluations)>(j.at("evaluations"), "resume state evaluations");
    j.at("last_loss").get_to(c.last_loss);
    j.at("has_loss").get_to(c.has_loss);
    j.at("success").get_to(c.success);
    j.at("wall_s").get_to(c.wall_s);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("resume state has a missing or mistyped counter: {}", e.what()));
  }
  return c;
}

void RunCounters::check() const {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw UserError(fmt::format("resume state: {}", what));
  };
  require(timesteps >= 0 && rollouts >= 0 && evaluations >= 0, "a counter (timesteps, rollouts, evaluations) is negative");
  require(evaluations <= rollouts, "more evaluations than rollouts");
  require(rollouts == 0 || timesteps % rollouts == 0, "timesteps are not a whole number of rollouts");
  require(std::isfinite(wall_s) && wall_s >= 0, "wall_s is not a finite number >= 0");
  require(!has_loss || std::isfinite(last_loss), "last_loss is not finite");
}

const nlohmann::json& ResumeState::at(const std::string& name) const {
  const auto it = components.find(name);
  if (it == components.end()) throw UserError(fmt::format("resume state: no {}", name));
  return it->second;
}

nlohmann::json ResumeState::to_json() const {
  nlohmann::json j = {{"format", "nlinkrl-resume"}, {"format_version", kFormatVersion}, {"counters", counters.to_json()}};
  for (const auto& [name, state] : components) j[name] = state;
  return j;
}

ResumeState ResumeState::from_json(const nlohmann::json& j) {
  if (!j.is_object() || j.value("format", "") != "nlinkrl-resume") throw UserError("not an nlinkrl resume file");
  const auto version = j.find("format_version");
  if (version == j.end() || *version != kFormatVersion)
    throw UserError(fmt::format("resume state is format_version {}, this nlinkrl reads {} (start the run anew)",
                                version == j.end() ? std::string("?") : version->dump(), kFormatVersion));
  ResumeState s;
  if (!j.contains("counters")) throw UserError("resume state has no counters");
  s.counters = RunCounters::from_json(j.at("counters"));
  for (const auto& [name, state] : j.items())
    if (name != "format" && name != "format_version" && name != "counters") s.components[name] = state;
  return s;
}

namespace {

std::vector<long> saved_timesteps(const std::string& dir) {
  std::vector<long> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  static const std::regex name(R"(resume_(\d+)\.json)");
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::smatch m;
    const std::string file = entry.path().filename().string();
    if (std::regex_match(file, m, name)) out.push_back(std::stol(m[1]));
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string checkpoint_path(const std::string& dir, const char* kind, long t, const char* ext) {
  return fmt::format("{}/{}_{:010d}.{}", dir, kind, t, ext);
}

}  // namespace

// One checkpoint: the policy file, then the resume file (it marks the checkpoint complete),
// then the oldest beyond `keep` removed.
struct CheckpointManager::Writer {
  struct Checkpoint {
    std::string dir;
    int keep = 0;
    long timesteps = 0;
    PolicyModuleSpec policy;
    nlohmann::json meta;
    std::string resume;

    void write() const {
      save_policy(checkpoint_path(dir, "policy", timesteps, "pt"), policy, meta);
      write_file_atomic(checkpoint_path(dir, "resume", timesteps, "json"), resume);
      auto all = saved_timesteps(dir);
      std::error_code ec;
      while (static_cast<int>(all.size()) > keep) {
        fs::remove(checkpoint_path(dir, "resume", all.front(), "json"), ec);
        fs::remove(checkpoint_path(dir, "policy", all.front(), "pt"), ec);
        all.erase(all.begin());
      }
    }
  };
  std::mutex mutex;
  std::string error;  // the first failure; no checkpoint is written after it

  std::string failure() {
    std::lock_guard<std::mutex> lock(mutex);
    return error;
  }
};

CheckpointManager::CheckpointManager(std::string run_dir, int keep)
    : run_dir_(std::move(run_dir)), keep_(keep), writer_(std::make_shared<Writer>()) {}

CheckpointManager::~CheckpointManager() = default;

void CheckpointManager::save(const ResumeState& state, const PolicyModuleSpec& policy,
                             const nlohmann::json& meta) {
  if (std::string e = writer_->failure(); !e.empty()) throw UserError(e);
  std::error_code ec;
  fs::create_directories(checkpoint_dir(), ec);
  if (ec) throw UserError(fmt::format("cannot create '{}': {}", checkpoint_dir(), ec.message()));
  auto c = std::make_shared<const Writer::Checkpoint>(
      Writer::Checkpoint{checkpoint_dir(), keep_, state.counters.timesteps, policy, meta, state.to_json().dump()});
  // Here and now, or (while LibTorch's plugin is being loaded) by the loading thread, in order.
  after_torch_plugin_load([w = writer_, c] {
    if (!w->failure().empty()) return;
    try {
      c->write();
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(w->mutex);
      w->error = e.what();
    }
  });
  if (std::string e = writer_->failure(); !e.empty()) throw UserError(e);
}

bool CheckpointManager::empty() const { return saved_timesteps(checkpoint_dir()).empty(); }

void CheckpointManager::wait() {
  wait_for_torch_plugin_tasks();
  if (std::string e = writer_->failure(); !e.empty()) throw UserError(e);
}

ResumeState read_resume_state(const std::string& text, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {  // parse errors and number overflow (1e99999)
    throw UserError(fmt::format("resume file '{}' is not valid JSON", path));
  }
  if (!j.is_object()) throw UserError(fmt::format("resume file '{}' is not a JSON object", path));
  ResumeState s = ResumeState::from_json(j);
  s.check();
  return s;
}

std::optional<ResumeState> CheckpointManager::latest(const std::function<void(const ResumeState&)>& fits) const {
  const auto all = saved_timesteps(checkpoint_dir());
  if (all.empty()) return std::nullopt;
  std::string newest_problem;
  for (auto t = all.rbegin(); t != all.rend(); ++t) {
    const std::string path = fmt::format("{}/resume_{:010d}.json", checkpoint_dir(), *t);
    std::string problem;
    try {
      ResumeState s = read_resume_state(read_file(path), path);
      if (fits) fits(s);
      if (!newest_problem.empty() || t != all.rbegin())
        fmt::print(stderr, "nlinkrl: note: resuming from the older checkpoint '{}'\n", path);
      return s;
    } catch (const UserError& e) {
      problem = e.what();
    }
    fmt::print(stderr, "nlinkrl: warning: checkpoint '{}' is unusable ({}); trying an older one\n", path, problem);
    if (newest_problem.empty()) newest_problem = fmt::format("'{}': {}", path, problem);
  }
  throw UserError(fmt::format("no usable checkpoint in '{}' (newest {})", checkpoint_dir(), newest_problem));
}

}  // namespace nlinkrl

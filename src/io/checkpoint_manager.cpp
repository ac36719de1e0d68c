#include "nlinkrl/io/checkpoint_manager.hpp"

#include <algorithm>
#include <mutex>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/io/torch_plugin.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {

namespace fs = std::filesystem;

nlohmann::json ResumeState::to_json() const {
  nlohmann::json j = {{"format", "nlinkrl-resume"}, {"format_version", 1},
          {"timesteps", timesteps}, {"rollouts", rollouts}, {"evaluations", evaluations},
          {"last_loss", last_loss}, {"has_loss", has_loss}, {"wall_s", wall_s},
          {"params", params}, {"adam_m", adam_m}, {"adam_v", adam_v}, {"adam_steps", adam_steps},
          {"rng_policy", rng_policy}, {"rng_shuffle", rng_shuffle}, {"rng_env", rng_env},
          {"env_states", env_states}, {"episode_steps", episode_steps},
          {"episode_starts", episode_starts}, {"curriculum", curriculum}, {"success", success}};
  if (!normalizer.is_null()) j["normalizer"] = normalizer;  // files without one stay as before
  if (!hard_starts.is_null()) j["hard_starts"] = hard_starts;
  return j;
}

ResumeState ResumeState::from_json(const nlohmann::json& j) {
  ResumeState s;
  try {
    if (j.value("format", "") != "nlinkrl-resume") throw UserError("not an nlinkrl resume file");
    s.timesteps = json_integer_as<decltype(s.timesteps)>(j.at("timesteps"), "resume state timesteps");
    s.rollouts = json_integer_as<decltype(s.rollouts)>(j.at("rollouts"), "resume state rollouts");
    s.evaluations = json_integer_as<decltype(s.evaluations)>(j.at("evaluations"), "resume state evaluations");
    j.at("last_loss").get_to(s.last_loss);
    j.at("has_loss").get_to(s.has_loss);
    j.at("wall_s").get_to(s.wall_s);
    j.at("params").get_to(s.params);
    j.at("adam_m").get_to(s.adam_m);
    j.at("adam_v").get_to(s.adam_v);
    s.adam_steps = json_integer_as<decltype(s.adam_steps)>(j.at("adam_steps"), "resume state adam_steps");
    j.at("rng_policy").get_to(s.rng_policy);
    j.at("rng_shuffle").get_to(s.rng_shuffle);
    j.at("rng_env").get_to(s.rng_env);
    j.at("env_states").get_to(s.env_states);
    s.episode_steps = json_integers_as<int>(j.at("episode_steps"), "resume state episode_steps");
    s.episode_starts = json_integers_as<std::uint8_t>(j.at("episode_starts"), "resume state episode_starts");
    s.curriculum = j.at("curriculum");
    j.at("success").get_to(s.success);
    if (j.contains("normalizer")) s.normalizer = j.at("normalizer");
    if (j.contains("hard_starts")) s.hard_starts = j.at("hard_starts");
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("resume state has a missing or mistyped field: {}", e.what()));
  }
  return s;
}

void ResumeState::check() const {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw UserError(fmt::format("resume state: {}", what));
  };
  auto finite = [](const auto& v) {
    return std::all_of(v.begin(), v.end(), [](auto x) { return std::isfinite(x); });
  };
  require(timesteps >= 0 && rollouts >= 0 && evaluations >= 0 && adam_steps >= 0,
          "a counter (timesteps, rollouts, evaluations, adam_steps) is negative");
  require(evaluations <= rollouts, "more evaluations than rollouts");
  require(rollouts == 0 || timesteps % rollouts == 0, "timesteps are not a whole number of rollouts");
  require(std::isfinite(wall_s) && wall_s >= 0, "wall_s is not a finite number >= 0");
  require(!has_loss || std::isfinite(last_loss), "last_loss is not finite");
  require(!params.empty() && finite(params), "params are empty or not finite");
  require(adam_m.size() == params.size() && adam_v.size() == params.size(),
          "the optimiser's moments do not match the parameters in size");
  require(finite(adam_m) && finite(adam_v) &&
              std::all_of(adam_v.begin(), adam_v.end(), [](float v) { return v >= 0; }),
          "the optimiser's moments are not finite (or a second moment is negative)");
  const size_t copies = episode_steps.size();
  require(copies >= 1, "episode_steps is empty");
  require(episode_starts.size() == copies, "episode_starts and episode_steps differ in size");
  require(std::all_of(episode_starts.begin(), episode_starts.end(), [](std::uint8_t b) { return b <= 1; }),
          "episode_starts holds a value other than 0 or 1");
  require(std::all_of(episode_steps.begin(), episode_steps.end(), [](int n) { return n >= 0; }),
          "episode_steps holds a negative step count");
  require(!env_states.empty() && env_states.size() % copies == 0, "env_states is not copies x state rows");
  require(finite(env_states), "env_states are not finite");
  require(rollouts == 0 || timesteps % (rollouts * static_cast<long>(copies)) == 0,
          "timesteps do not match the rollouts of this many copies");
  for (const std::string* r : {&rng_policy, &rng_shuffle, &rng_env}) {
    std::istringstream in(*r);
    std::mt19937_64 g;
    in >> g;
    require(static_cast<bool>(in), "a random-generator state cannot be read");
  }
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
      Writer::Checkpoint{checkpoint_dir(), keep_, state.timesteps, policy, meta, state.to_json().dump()});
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

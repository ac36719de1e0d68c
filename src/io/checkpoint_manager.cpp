#include "nlinkrl/io/checkpoint_manager.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>

#include <fmt/format.h>

#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

namespace fs = std::filesystem;

nlohmann::json ResumeState::to_json() const {
  return {{"format", "nlinkrl-resume"}, {"format_version", 1},
          {"timesteps", timesteps}, {"rollouts", rollouts}, {"evaluations", evaluations},
          {"last_loss", last_loss}, {"has_loss", has_loss}, {"wall_s", wall_s},
          {"params", params}, {"adam_m", adam_m}, {"adam_v", adam_v}, {"adam_steps", adam_steps},
          {"rng_policy", rng_policy}, {"rng_shuffle", rng_shuffle}, {"rng_env", rng_env},
          {"env_states", env_states}, {"episode_steps", episode_steps},
          {"episode_starts", episode_starts}, {"curriculum", curriculum}, {"success", success}};
}

ResumeState ResumeState::from_json(const nlohmann::json& j) {
  if (j.value("format", "") != "nlinkrl-resume") throw UserError("not an nlinkrl resume file");
  ResumeState s;
  try {
    j.at("timesteps").get_to(s.timesteps);
    j.at("rollouts").get_to(s.rollouts);
    j.at("evaluations").get_to(s.evaluations);
    j.at("last_loss").get_to(s.last_loss);
    j.at("has_loss").get_to(s.has_loss);
    j.at("wall_s").get_to(s.wall_s);
    j.at("params").get_to(s.params);
    j.at("adam_m").get_to(s.adam_m);
    j.at("adam_v").get_to(s.adam_v);
    j.at("adam_steps").get_to(s.adam_steps);
    j.at("rng_policy").get_to(s.rng_policy);
    j.at("rng_shuffle").get_to(s.rng_shuffle);
    j.at("rng_env").get_to(s.rng_env);
    j.at("env_states").get_to(s.env_states);
    j.at("episode_steps").get_to(s.episode_steps);
    j.at("episode_starts").get_to(s.episode_starts);
    s.curriculum = j.at("curriculum");
    j.at("success").get_to(s.success);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("resume state is incomplete: {}", e.what()));
  }
  return s;
}

CheckpointManager::CheckpointManager(std::string run_dir, int keep) : run_dir_(std::move(run_dir)), keep_(keep) {}

std::vector<long> CheckpointManager::saved_timesteps() const {
  std::vector<long> out;
  std::error_code ec;
  if (!fs::is_directory(checkpoint_dir(), ec)) return out;
  static const std::regex name(R"(resume_(\d+)\.json)");
  for (const auto& entry : fs::directory_iterator(checkpoint_dir(), ec)) {
    std::smatch m;
    const std::string file = entry.path().filename().string();
    if (std::regex_match(file, m, name)) out.push_back(std::stol(m[1]));
  }
  std::sort(out.begin(), out.end());
  return out;
}

void CheckpointManager::save(const ResumeState& state, const torch::jit::Module& policy,
                             const nlohmann::json& meta) {
  std::error_code ec;
  fs::create_directories(checkpoint_dir(), ec);
  if (ec) throw UserError(fmt::format("cannot create '{}': {}", checkpoint_dir(), ec.message()));
  auto path = [&](const char* kind, long t, const char* ext) {
    return fmt::format("{}/{}_{:010d}.{}", checkpoint_dir(), kind, t, ext);
  };
  save_policy(path("policy", state.timesteps, "pt"), policy, meta);
  write_file_atomic(path("resume", state.timesteps, "json"), state.to_json().dump());
  auto all = saved_timesteps();
  while (static_cast<int>(all.size()) > keep_) {
    fs::remove(path("resume", all.front(), "json"), ec);
    fs::remove(path("policy", all.front(), "pt"), ec);
    all.erase(all.begin());
  }
}

std::optional<ResumeState> CheckpointManager::latest() const {
  const auto all = saved_timesteps();
  if (all.empty()) return std::nullopt;
  const std::string path = fmt::format("{}/resume_{:010d}.json", checkpoint_dir(), all.back());
  std::ifstream in(path);
  try {
    return ResumeState::from_json(nlohmann::json::parse(in));
  } catch (const nlohmann::json::exception&) {
    throw UserError(fmt::format("resume file '{}' is not valid JSON", path));
  }
}

}  // namespace nlinkrl

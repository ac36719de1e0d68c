#include "nlinkrl/train/attempts.hpp"

#include <filesystem>
#include <optional>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {
namespace fs = std::filesystem;

namespace {

// A finished attempt's summary.json, or nothing if the attempt has not finished.
std::optional<TrainSummary> finished_attempt(const std::string& dir) {
  const std::string path = dir + "/summary.json";
  if (!fs::exists(path)) return std::nullopt;
  const auto j = nlohmann::json::parse(read_file(path), nullptr, false);
  if (j.is_discarded()) throw UserError(fmt::format("{} is not valid JSON: the run folder is damaged", path));
  return TrainSummary::from_json(j, path);
}

// The run's summary: the last attempt's outcome, policy and fresh sets, and the cost of all.
TrainSummary combined(const std::vector<TrainSummary>& tries, std::uint64_t run_seed) {
  TrainSummary out = tries.back();
  out.seed = run_seed;
  out.timesteps = 0;
  out.wall_s = out.rollout_s = out.update_s = out.eval_s = out.confirm_s = 0;
  out.evaluations = 0;
  for (const auto& t : tries) {
    out.timesteps += t.timesteps;
    out.wall_s += t.wall_s;
    out.rollout_s += t.rollout_s;
    out.update_s += t.update_s;
    out.eval_s += t.eval_s;
    out.confirm_s += t.confirm_s;
    out.evaluations += t.evaluations;
    out.attempts.push_back({t.seed, t.success, t.timesteps, t.wall_s, t.evaluations});
  }
  return out;
}

}  // namespace

std::uint64_t attempt_seed(std::uint64_t seed, int attempt) {
  if (attempt <= 1) return seed;
  const std::uint64_t tag = 0x617474656d7074ULL;  // "attempt"
  return splitmix64(splitmix64(seed ^ tag) + static_cast<std::uint64_t>(attempt));
}

std::string attempt_dir(const std::string& run_dir, int attempt) { return fmt::format("{}/attempt_{}", run_dir, attempt); }

TrainSummary train_attempts(const TrainConfig& config, const std::string& run_dir, bool resume,
                            const TrainOptions& options, const TrainOne& train_one) {
  const std::string summary_path = run_dir + "/summary.json";
  if (resume) {
    if (const auto done = finished_attempt(run_dir); done && done->success)
      throw UserError(fmt::format("the run in '{}' already succeeded", run_dir));
  } else {  // a new run: attempts of an earlier one in this directory would be mistaken for its own
    for (int a = 1; fs::exists(attempt_dir(run_dir, a)); ++a) fs::remove_all(attempt_dir(run_dir, a));
  }
  write_file_atomic(run_dir + "/config.toml", config.to_toml());
  std::vector<TrainSummary> tries;
  for (int a = 1; a <= config.attempts; ++a) {
    TrainConfig one = config;
    one.seed = attempt_seed(config.seed, a);
    one.attempts = 1;
    const std::string dir = attempt_dir(run_dir, a);
    // On resume, a finished attempt is read back (the last one is resumed instead, so that a
    // larger budget continues it, as for a single run); a started one goes on from its last
    // checkpoint; anything else starts clean.
    const auto done = resume ? finished_attempt(dir) : std::nullopt;
    if (done && (done->success || a < config.attempts)) {
      tries.push_back(*done);
      if (done->success) break;
      continue;
    }
    const bool go_on = resume && !CheckpointManager(dir, 1).empty();
    if (!go_on) fs::remove_all(dir);
    if (!options.quiet && a > 1)
      fmt::print("nlinkrl train: attempt {} of {} (seed {}): attempt {} ended without passing\n", a,
                 config.attempts, one.seed, a - 1);
    tries.push_back(train_one(one, dir, go_on));
    if (tries.back().success) break;
  }
  // The final policy is the last attempt's: copied beside the run's summary, both atomically.
  write_file_atomic(run_dir + "/policy.pt", read_file(attempt_dir(run_dir, static_cast<int>(tries.size())) + "/policy.pt"));
  const TrainSummary out = combined(tries, config.seed);
  write_file_atomic(summary_path, out.to_json().dump(2) + "\n");
  if (!options.quiet)
    fmt::print("nlinkrl train: {} after {} attempt{}, {} timesteps in all; {}/policy.pt, summary.json\n",
               out.success ? "SUCCESS" : "no success", tries.size(), tries.size() == 1 ? "" : "s", out.timesteps,
               run_dir);
  return out;
}

}  // namespace nlinkrl

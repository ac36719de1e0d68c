// Crash consistency (issue section 8): `nlinkrl train` and `nlinkrl sweep` SIGKILLed at
// pseudo-random moments (fixed seed), then resumed / re-run, must end exactly where an
// uninterrupted run ends. Kill moments are drawn over the reference run's measured duration,
// so they fall in start-up, rollouts, checkpoint writes, evaluations and the final phase alike.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "repeats.hpp"
#include "temp_dir.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace {

// SIGKILLs per test: 20, as the issue asks; 4 in the sanitized pass (tests/repeats.hpp).
constexpr int kKills = nlinkrl::test::repeats(20, 4);
constexpr int kMaxAttempts = 200; // a chain that never finishes is a failure, not a hang

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Outcome {
  bool killed = false;  // SIGKILL arrived while it ran
  int code = -1;        // exit code otherwise
  double seconds = 0;
};

// Runs NLINKRL_BINARY with `args` (stdout and stderr to `log`) and SIGKILLs it after `delay_s`
// unless it has finished by then (delay_s < 0: never). The child is reaped only after the
// kill, so its pid cannot have been reused.
Outcome run_killed_after(const std::vector<std::string>& args, const std::string& log, double delay_s) {
  std::vector<std::string> all = {NLINKRL_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, NLINKRL_BINARY, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(spawned == 0);
  if (delay_s >= 0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));  // the kill moment
    ::kill(pid, SIGKILL);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  Outcome o;
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

// CSV rows without the named wall-clock columns, keyed by their first column.
std::map<std::string, std::string> rows_without(const std::string& path, const std::vector<std::string>& drop,
                                                std::map<std::string, int>* counts = nullptr) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) header.push_back(cell);
  }
  std::map<std::string, std::string> out;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    INFO(path << ": " << line);
    REQUIRE(cells.size() == header.size());  // never a torn or merged line
    std::string kept;
    for (std::size_t c = 0; c < cells.size(); ++c)
      if (std::find(drop.begin(), drop.end(), header[c]) == drop.end()) kept += cells[c] + ",";
    if (counts) ++(*counts)[cells[0]];
    out[cells[0]] = kept;
  }
  return out;
}

// A complete checkpoint: resume_<t>.json itself, not the temporary of one killed mid-write
// (resume_<t>.json.tmp.PID), which the resumed run would remove and then have nothing.
bool has_checkpoint(const std::string& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir + "/checkpoints", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("resume_", 0) == 0 && name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0) return true;
  }
  return false;
}

std::string summary_outcome(const std::string& dir) {
  const auto j = nlohmann::json::parse(read_bytes(dir + "/summary.json"));
  return j.at("success").dump() + " " + j.at("timesteps").dump() + " " + j.at("eval_passed").dump() + " " +
         j.at("evaluations").dump() + " " + j.at("reeval").dump();
}

}  // namespace

TEST_CASE("a training SIGKILLed 20 times (4 when sanitized) and resumed each time equals the uninterrupted run", "[crash][train]") {
  const auto dir = nlinkrl::test::fresh_dir("crash", "train", true);
  const std::string config = dir + "/config_in.toml";
  // A checkpoint every rollout; the default budget, so the run succeeds (about 23 rollouts)
  // and the kills also hit the evaluations and the final phase (policy.pt, three re-evaluation sets, so that window is wide).
  std::ofstream(config) << "[run]\nseed = 5\ncheckpoint_every = 1\n[eval]\nreeval_sets = 3\n";
  const std::string ref = dir + "/ref";
  const auto straight = run_killed_after({"train", "--links", "1", "--config", config, "--out", ref, "--quiet"},
                                         dir + "/ref.log", -1);
  REQUIRE(straight.code == 0);
  const std::vector<std::string> wall = {"wall_s", "steps_per_s"};
  const auto ref_rows = rows_without(ref + "/progress.csv", wall);
  const auto ref_policy = read_bytes(ref + "/policy.pt");
  REQUIRE(ref_rows.size() > 10);
  REQUIRE(!ref_policy.empty());

  std::mt19937_64 moments(20261216);
  std::uniform_real_distribution<double> delay(0.0, 0.5 * straight.seconds);
  int kills = 0, chains = 0;
  for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
    const std::string run = dir + "/run" + std::to_string(chains), log = run + ".log";
    // Killed before its first checkpoint, a run can only start over; afterwards it resumes.
    const auto args = has_checkpoint(run)
                          ? std::vector<std::string>{"train", "--resume", run, "--quiet"}
                          : std::vector<std::string>{"train", "--links", "1", "--config", config, "--out", run, "--quiet"};
    // A kill after summary.json (the last file) but before exit leaves a finished run.
    Outcome o;
    o.code = 0;
    if (!fs::exists(run + "/summary.json")) o = run_killed_after(args, log, kills < kKills ? delay(moments) : -1);
    if (o.killed) {
      ++kills;
      continue;
    }
    INFO("chain " << chains << ", attempt " << attempt << ", " << kills << " kills so far:\n" << read_bytes(log));
    REQUIRE(o.code == 0);
    CHECK(rows_without(run + "/progress.csv", wall) == ref_rows);
    CHECK(read_bytes(run + "/policy.pt") == ref_policy);
    CHECK(summary_outcome(run) == summary_outcome(ref));
    ++chains;
    if (kills >= kKills) break;
  }
  CHECK(kills >= kKills);
  // A run with another seed differs, so the comparisons above can fail.
  const std::string other = dir + "/other";
  REQUIRE(run_killed_after({"train", "--links", "1", "--config", config, "--seed", "6", "--max-steps", "2560",
                            "--out", other, "--quiet"},
                           dir + "/other.log", -1)
              .code == 0);
  CHECK(rows_without(other + "/progress.csv", wall).at("1") != ref_rows.at("1"));
  fs::remove_all(dir);
}

TEST_CASE("a sweep SIGKILLed 20 times (4 when sanitized) and re-run has every cell exactly once, as uninterrupted", "[crash][sweep]") {
  const auto dir = nlinkrl::test::fresh_dir("crash", "sweep", true);
  const std::string spec = dir + "/spec_in.toml";
  // 12 cells of one rollout each, two at a time: kills land inside trainings, between
  // them and in results.csv appends.
  std::ofstream(spec) << "[sweep]\ncases = 2\n[fixed.run]\nmax_steps = 1280\ncheckpoint_every = 1\n"
                         "[fixed.eval]\nreeval_sets = 0\n[fixed.curriculum]\ndecay_steps = 500\n[[axis]]\nkey = \"values\"\npattern = \"1,n\"\n"
                         "n = [0.5, 1]\n[[axis]]\nkey = \"ppo.n_epochs\"\nvalues = [2, 4, 6]\n";
  const std::string ref = dir + "/ref";
  const auto straight = run_killed_after({"sweep", spec, "--out", ref, "--jobs", "2", "--quiet"}, dir + "/ref.log", -1);
  REQUIRE(straight.code == 0);
  const std::vector<std::string> wall = {"wall_s"};
  const auto ref_rows = rows_without(ref + "/results.csv", wall);
  REQUIRE(ref_rows.size() == 12);

  std::mt19937_64 moments(20261217);
  std::uniform_real_distribution<double> delay(0.0, 0.4 * straight.seconds);
  int kills = 0, chains = 0;
  for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
    const std::string out = dir + "/out" + std::to_string(chains), log = out + ".log";
    const auto o = run_killed_after({"sweep", spec, "--out", out, "--jobs", "2", "--quiet"}, log,
                                    kills < kKills ? delay(moments) : -1);
    if (o.killed) {
      ++kills;
      continue;
    }
    INFO("chain " << chains << ", attempt " << attempt << ", " << kills << " kills so far:\n" << read_bytes(log));
    REQUIRE(o.code == 0);
    std::map<std::string, int> counts;
    CHECK(rows_without(out + "/results.csv", wall, &counts) == ref_rows);
    for (const auto& [cell, n] : counts) CHECK(n == 1);
    ++chains;
    if (kills >= kKills) break;
  }
  CHECK(kills >= kKills);
  fs::remove_all(dir);
}

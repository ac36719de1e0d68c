// Folders and processes that must not be shared or left behind (issue 38): a merge takes the
// sweep lock and writes only into a new, empty or earlier-merge folder; a training holds its
// run folder; animate's renderer dies with it and its temporaries go.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "cli_run.hpp"
#include "nlinkrl/sweep/results_file.hpp"
#include "nlinkrl/sweep/sweep_runner.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"
#include "nlinkrl/util/dir_lock.hpp"
#include "temp_dir.hpp"

extern char** environ;

namespace fs = std::filesystem;
using nlinkrl::test::count_lines;
using nlinkrl::test::read_text;
using nlinkrl::test::check_one_line_error;
using nlinkrl::test::run_cli;

namespace {

// A finished shard folder made by hand (no training): spec.toml, shard.json, cells/, and one
// results row per cell of `cells`.
void make_shard(const nlinkrl::SweepSpec& spec, const std::string& dir, const std::vector<long>& cells) {
  fs::create_directories(dir + "/cells");
  std::ofstream(dir + "/spec.toml") << spec.canonical();
  std::ofstream(dir + "/shard.json") << "{}\n";
  std::ofstream results(dir + "/results.csv");
  results << nlinkrl::join_csv(nlinkrl::results_header(spec)) << "\n";
  for (long c : cells) results << c << "," << c << ",true,1280,1.000,50,50,0,0,1\n";
}

const char* kTwoCells = "[sweep]\ncases = 2\n[fixed.run]\nmax_steps = 1280\n";
const char* kOtherTwoCells = "[sweep]\ncases = 2\n[fixed.run]\nmax_steps = 2560\n";

}  // namespace

TEST_CASE("sweep merge takes the folder's lock and writes only into a new, empty or earlier-merge folder",
          "[reliability][sweep][merge]") {
  const std::string dir = nlinkrl::test::fresh_dir("relf", "merge", true);
  const auto spec = nlinkrl::SweepSpec::from_string(kTwoCells, "a.toml");
  const auto other = nlinkrl::SweepSpec::from_string(kOtherTwoCells, "b.toml");
  make_shard(spec, dir + "/s1", {0});
  make_shard(spec, dir + "/s2", {1});
  make_shard(other, dir + "/o1", {0, 1});
  const std::string merge = "sweep merge " + dir + "/s1 " + dir + "/s2 --out ";

  // A folder a running sweep holds: refused, nothing in it touched.
  fs::create_directories(dir + "/live");
  std::ofstream(dir + "/live/spec.toml") << other.canonical();
  {
    const nlinkrl::DirectoryLock held(dir + "/live", "sweep");
    std::ofstream(dir + "/live/merge.json") << "{}\n";  // even one that looks like a merge
    check_one_line_error(merge + dir + "/live", "is in use by another sweep (pid " + std::to_string(::getpid()));
  }
  CHECK(read_text(dir + "/live/spec.toml") == other.canonical());
  CHECK_FALSE(fs::exists(dir + "/live/results.csv"));

  // A finished shard of another sweep: its cells/ would sit beside this spec.
  check_one_line_error(merge + dir + "/o1", "is not empty and not an earlier merge");
  CHECK(read_text(dir + "/o1/spec.toml") == other.canonical());
  // A folder of the user's: refused before a .lock is put into it.
  fs::create_directories(dir + "/mine");
  std::ofstream(dir + "/mine/notes.txt") << "mine\n";
  check_one_line_error(merge + dir + "/mine", "it holds 'notes.txt'");
  CHECK_FALSE(fs::exists(dir + "/mine/.lock"));
  // spec.toml without the merge marker is a sweep's folder, not a merge.
  fs::create_directories(dir + "/bare");
  std::ofstream(dir + "/bare/spec.toml") << spec.canonical();
  check_one_line_error(merge + dir + "/bare", "holds a sweep, not an earlier merge");
  // A file where the folder should be.
  std::ofstream(dir + "/file") << "x\n";
  check_one_line_error(merge + dir + "/file", "exists and is not a folder");

  // New and empty folders are fine, and so is repeating the merge into its own output.
  fs::create_directories(dir + "/empty");
  for (const std::string& out : std::vector<std::string>{dir + "/new", dir + "/empty", dir + "/new"}) {
    const auto r = run_cli(merge + out);
    INFO(r.out);
    CHECK(r.code == 0);
    CHECK(count_lines(read_text(out + "/results.csv")) == 3);
    CHECK(read_text(out + "/spec.toml") == spec.canonical());
  }
  // ... but not a merge of another spec over it.
  check_one_line_error("sweep merge " + dir + "/o1 --out " + dir + "/new", "holds the merge of another sweep");
  CHECK(read_text(dir + "/new/spec.toml") == spec.canonical());
  fs::remove_all(dir);
}

namespace {

// The processes whose command line holds `needle` (zombies have none, so they do not count).
std::vector<pid_t> processes_with(const std::string& needle) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = read_text(e.path().string() + "/cmdline");
    for (char& c : cmdline) c = c == '\0' ? ' ' : c;
    if (cmdline.find(needle) != std::string::npos) out.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

// Polls `done` until it holds or `seconds` pass: a deadline for a condition, not a delay.
template <class F>
bool eventually(F done, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

std::vector<std::string> animate_temporaries(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".animate-") != std::string::npos) out.push_back(e.path().string());
  return out;
}

pid_t spawn_nlinkrl(const std::vector<std::string>& args) {
  std::vector<std::string> argv_s{NLINKRL_BINARY};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, NLINKRL_BINARY, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(err == 0);
  return pid;
}

const std::string kPolicy1 = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";

}  // namespace

TEST_CASE("killing animate kills its renderer and leaves no temporaries", "[reliability][animate][kill]") {
  const std::string dir = nlinkrl::test::fresh_dir("relf", "animkill", true);
  const std::string out = dir + "/o.gif";
  for (const int sig : {SIGINT, SIGTERM, SIGKILL}) {
    INFO("signal " << sig);
    const pid_t parent = spawn_nlinkrl({"animate", kPolicy1, "--out", out, "--seconds", "6"});
    // The renderer is the python3 reading this animate's drawing spec.
    const std::string spec = fmt::format(".o.gif.animate-{}.json", parent);
    REQUIRE(eventually([&] { return !processes_with(spec).empty(); }, 120));
    REQUIRE(::kill(parent, sig) == 0);
    int status = 0;
    REQUIRE(::waitpid(parent, &status, 0) == parent);
    CHECK(WIFSIGNALED(status));
    CHECK(WTERMSIG(status) == sig);
    // INT and TERM: the handler killed and reaped the renderer before removing the files.
    if (sig != SIGKILL) {
      CHECK(processes_with(spec).empty());
      CHECK(animate_temporaries(dir).empty());
    }
    // KILL: the kernel kills the renderer (PR_SET_PDEATHSIG); it must not draw on.
    CHECK(eventually([&] { return processes_with(spec).empty(); }, 10));
    CHECK_FALSE(fs::exists(out));
  }
  // The SIGKILLed run's files name its dead pid: the next animate into the folder removes them.
  CHECK_FALSE(animate_temporaries(dir).empty());
  const auto r = run_cli("animate " + kPolicy1 + " --out " + out + " --seconds 0.2 --fps 5");
  INFO(r.out);
  CHECK(r.code == 0);
  CHECK(animate_temporaries(dir).empty());
  CHECK(fs::exists(out));
  fs::remove_all(dir);
}

TEST_CASE("one folder, one training: a second train or --resume into a held folder is refused",
          "[reliability][train][lock]") {
  const std::string dir = nlinkrl::test::fresh_dir("relf", "trainlock", true);
  const std::string run = dir + "/run";
  REQUIRE(run_cli("train --max-steps 1280 --quiet --out " + run).code == 0);
  {
    // This process holds the folder, as a still-running first training would.
    const nlinkrl::DirectoryLock held(run, "training");
    const std::string before = read_text(run + "/progress.csv");
    const std::string holder = "is in use by another training (pid " + std::to_string(::getpid());
    check_one_line_error("train --resume " + run + " --max-steps 2560 --quiet", holder);
    check_one_line_error("train --max-steps 1280 --quiet --out " + run, holder);
    CHECK(read_text(run + "/progress.csv") == before);
  }
  // Released: the resume runs.
  const auto r = run_cli("train --resume " + run + " --max-steps 2560 --quiet");
  INFO(r.out);
  CHECK(r.code == 0);
  fs::remove_all(dir);
}

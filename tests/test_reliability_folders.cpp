// Folders and processes that must not be shared or left behind (issue 38): a merge takes the
// sweep lock and writes only into a new, empty or earlier-merge folder.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "cli_run.hpp"
#include "nlinkrl/sweep/results_file.hpp"
#include "nlinkrl/sweep/sweep_runner.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"
#include "nlinkrl/util/dir_lock.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using nlinkrl::test::count_lines;
using nlinkrl::test::read_text;
using nlinkrl::test::run_cli;

namespace {

// One line on stderr, exit 2, naming `expected`; stdout is not looked at.
void folders_one_line_error(const std::string& args, const std::string& expected) {
  const auto r = run_cli(args + " 2>&1 >/dev/null", false);
  INFO("nlinkrl " << args << "\n" << r.out);
  CHECK(r.code == 2);
  CHECK(count_lines(r.out) == 1);
  CHECK_THAT(r.out, Catch::Contains("nlinkrl: error: "));
  CHECK_THAT(r.out, Catch::Contains(expected));
}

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
    folders_one_line_error(merge + dir + "/live", "is in use by another sweep (pid " + std::to_string(::getpid()));
  }
  CHECK(read_text(dir + "/live/spec.toml") == other.canonical());
  CHECK_FALSE(fs::exists(dir + "/live/results.csv"));

  // A finished shard of another sweep: its cells/ would sit beside this spec.
  folders_one_line_error(merge + dir + "/o1", "is not empty and not an earlier merge");
  CHECK(read_text(dir + "/o1/spec.toml") == other.canonical());
  // A folder of the user's: refused before a .lock is put into it.
  fs::create_directories(dir + "/mine");
  std::ofstream(dir + "/mine/notes.txt") << "mine\n";
  folders_one_line_error(merge + dir + "/mine", "it holds 'notes.txt'");
  CHECK_FALSE(fs::exists(dir + "/mine/.lock"));
  // spec.toml without the merge marker is a sweep's folder, not a merge.
  fs::create_directories(dir + "/bare");
  std::ofstream(dir + "/bare/spec.toml") << spec.canonical();
  folders_one_line_error(merge + dir + "/bare", "holds a sweep, not an earlier merge");
  // A file where the folder should be.
  std::ofstream(dir + "/file") << "x\n";
  folders_one_line_error(merge + dir + "/file", "exists and is not a folder");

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
  folders_one_line_error("sweep merge " + dir + "/o1 --out " + dir + "/new", "holds the merge of another sweep");
  CHECK(read_text(dir + "/new/spec.toml") == spec.canonical());
  fs::remove_all(dir);
}

// The last classes of bad input (issue 38): temporaries left behind, an output that is an
// input, empty strings taken as defaults, exit codes for user-caused conditions, and the small
// inconsistencies. Inputs of the later classes (10, 11, 12) are kept as files in tests/regressions/.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "cli_run.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/same_file.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using nlinkrl::test::count_lines;
using nlinkrl::test::read_text;
using nlinkrl::test::check_one_line_error;
using nlinkrl::test::run_cli;

namespace {

const std::string kPolicyIn = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";

// Files in `dir` (recursively) whose name marks a temporary.
std::vector<std::string> leftovers_in(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.find(".tmp.") != std::string::npos || n.find(".animate-") != std::string::npos) out.push_back(n);
  }
  return out;
}

// A process id that no process has: a child that has exited and been reaped.
pid_t dead_pid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  REQUIRE(pid > 0);
  REQUIRE(::waitpid(pid, nullptr, 0) == pid);
  return pid;
}

}  // namespace

TEST_CASE("no temporaries left: animate's failed outputs, and a resume sweeps its run folder's stale ones",
          "[reliability][temporaries]") {
  const std::string dir = nlinkrl::test::fresh_dir("reli", "temps", true);
  const std::string animate = "animate " + kPolicyIn + " --seconds 0.2 --fps 5 --out " + dir + "/a.gif";
  check_one_line_error(animate + " --trajectory /dev/full", "No space left on device");
  fs::create_directories(dir + "/adir");
  check_one_line_error(animate + " --trajectory " + dir + "/adir", "it is a directory");
  CHECK(leftovers_in(dir).empty());
  CHECK_FALSE(fs::exists(dir + "/a.gif"));

  // A run killed mid-write left temporaries; the resume removes those of dead processes only.
  const std::string run = dir + "/run";
  REQUIRE(run_cli("train --max-steps 1280 --quiet --out " + run).code == 0);
  const pid_t dead = dead_pid();
  const std::vector<std::string> stale = {run + "/progress.csv.tmp." + std::to_string(dead),
                                          run + "/checkpoints/resume_0000001280.json.tmp." + std::to_string(dead)};
  const std::string live = run + "/summary.json.tmp." + std::to_string(::getpid());  // this process runs
  for (const auto& p : stale) std::ofstream(p) << "torn";
  std::ofstream(live) << "in use";
  const auto r = run_cli("train --resume " + run + " --max-steps 2560 --quiet");
  INFO(r.out);
  CHECK(r.code == 0);
  for (const auto& p : stale) CHECK_FALSE(fs::exists(p));
  CHECK(fs::exists(live));
  // The helper on its own: the marker must be followed by a whole pid.
  std::ofstream(dir + "/x.tmp.") << "";
  std::ofstream(dir + "/x.tmp.12ab") << "";
  std::ofstream(dir + "/x.tmp." + std::to_string(dead) + ".png") << "";
  CHECK(nlinkrl::remove_stale_temporaries(dir, ".tmp.", false) == 1);
  CHECK(fs::exists(dir + "/x.tmp."));
  CHECK(fs::exists(dir + "/x.tmp.12ab"));
  fs::remove_all(dir);
}

TEST_CASE("an output that is an input, by file identity, is refused before any work", "[reliability][same-file]") {
  const std::string dir = nlinkrl::test::fresh_dir("reli", "same", true);
  const std::string p = dir + "/p.pt";
  fs::copy_file(kPolicyIn, p);
  const std::string policy = read_text(p);
  fs::create_symlink(p, dir + "/link.pt");
  fs::create_hard_link(p, dir + "/hard.pt");
  fs::create_directories(dir + "/sub");
  const std::string eval = "eval " + p + " --tests 2 --n-eval 50";
  check_one_line_error(eval + " --dump-actions " + p, "--dump-actions '" + p + "' is the same file as the policy");
  check_one_line_error(eval + " --dump-actions " + dir + "/sub/../p.pt", "is the same file as the policy");
  check_one_line_error(eval + " --dump-actions " + dir + "/link.pt", "is the same file as the policy");
  check_one_line_error(eval + " --dump-actions " + dir + "/hard.pt", "is the same file as the policy");
  check_one_line_error(eval + " --trace-test 1 --trace " + p, "--trace '" + p + "' is the same file as the policy");
  // Two outputs into one file that does not exist yet.
  check_one_line_error(eval + " --trace-test 1 --trace " + dir + "/x.csv --dump-actions " + dir + "/sub/../x.csv",
                        "is the same file as --dump-actions");
  CHECK(read_text(p) == policy);
  CHECK_FALSE(fs::exists(dir + "/x.csv"));
  // Devices are not files: two outputs to /dev/null are fine.
  CHECK(run_cli(eval + " --trace-test 1 --trace /dev/null --dump-actions /dev/null").code == 0);

  const std::string animate = "animate " + p + " --seconds 0.2 --fps 5";
  check_one_line_error(animate + " --out " + dir + "/a.gif --trajectory " + p, "--trajectory '" + p + "' is the same file as the policy");
  check_one_line_error(animate + " --out " + dir + "/a.gif --trajectory " + dir + "/a.gif", "is the same file as --out");
  check_one_line_error(animate + " --out " + dir + "/a.gif --compare " + dir + "/hard.pt --trajectory " + dir + "/link.pt",
                        "is the same file as the policy");
  CHECK(read_text(p) == policy);

  std::ofstream(dir + "/c.toml") << "[model]\nlinks = 1\n";
  check_one_line_error("lqr --config " + dir + "/c.toml --out " + dir + "/c.toml", "--out '" + dir + "/c.toml' is the same file as --config");
  CHECK(read_text(dir + "/c.toml") == "[model]\nlinks = 1\n");
  fs::create_directories(dir + "/run");
  std::ofstream(dir + "/run/config.toml") << "[run]\nmax_steps = 1280\n";
  check_one_line_error("train --config " + dir + "/run/config.toml --out " + dir + "/run", "is the same file as --config");
  CHECK(read_text(dir + "/run/config.toml") == "[run]\nmax_steps = 1280\n");

  // A zone written over the zone.csv it overlays.
  const std::string zone = "zone " + p + " --grid 3 --tests-per-cell 1 --n-eval 50 --no-plot --out " + dir + "/z";
  REQUIRE(run_cli(zone).code == 0);
  const std::string before = read_text(dir + "/z/zone.csv");
  // (without --no-plot, which --overlay excludes: refused before any work, nothing is drawn)
  check_one_line_error("zone " + p + " --grid 3 --tests-per-cell 1 --n-eval 50 --out " + dir + "/z --overlay " + dir + "/z",
                        "is the same file as --overlay");
  CHECK(read_text(dir + "/z/zone.csv") == before);

  // The helper on its own: inputs may repeat (eval A --compare A), outputs may not clash.
  using nlinkrl::refuse_output_overwriting;
  CHECK_NOTHROW(refuse_output_overwriting({{"a", p}, {"b", p}}, {{"o", dir + "/new.csv"}}));
  CHECK_NOTHROW(refuse_output_overwriting({{"a", p}}, {{"o", ""}, {"o2", ""}}));
  CHECK_THROWS_AS(refuse_output_overwriting({}, {{"o", dir + "/n"}, {"o2", dir + "/sub/../n"}}), nlinkrl::UserError);
  fs::remove_all(dir);
}

TEST_CASE("an empty string for a text option is an error, not the default", "[reliability][empty]") {
  // Each once wrote to (or read) the default: runs/1link_seed0/, no trace, tools/animate.py.
  for (const std::string& args : std::vector<std::string>{"train --out ''", "train --preset ''", "train --out=", "eval " + kPolicyIn + " --dump-actions ''",
        "eval " + kPolicyIn + " --trace '' --trace-test 1", "eval ''", "animate " + kPolicyIn + " --out a.gif --trajectory ''",
        "animate " + kPolicyIn + " --out a.gif --script ''", "animate " + kPolicyIn + " --out a.gif --title ''",
        "zone " + kPolicyIn + " --axes ''", "zone " + kPolicyIn + " --plot-script ''", "zone " + kPolicyIn + " --out ''",
        "lqr --links 1 --out ''", "sweep --shard=", "simulate --links 1 --force-csv ''"})
    check_one_line_error(args, "an empty value is not allowed");
}

TEST_CASE("user-caused ends of sweep and merge exit 2, not 1 (internal errors)", "[reliability][exit-codes]") {
  const std::string dir = nlinkrl::test::fresh_dir("reli", "exit", true);
  std::ofstream(dir + "/spec.toml") << "[sweep]\ncases = 2\n[fixed.run]\nmax_steps = 1280\n";
  // Every cell fails as the machine refuses its run folder: cells/ leads into /proc/sys, where
  // not even root can create one (and which has no entry named as a cell).
  fs::create_directories(dir + "/sw");
  fs::create_directory_symlink("/proc/sys", dir + "/sw/cells");
  const auto failed = run_cli("sweep " + dir + "/spec.toml --out " + dir + "/sw --quiet --jobs 1 2>&1 >/dev/null", false);
  INFO(failed.out);
  CHECK(failed.code == 2);
  CHECK(count_lines(failed.out) == 1);
  CHECK_THAT(failed.out, Catch::Contains("nlinkrl: error: 2 cell(s) failed"));
  // A merge with a missing cell: its report on stdout, one error line, exit 2.
  fs::create_directories(dir + "/s1");
  const auto spec = read_text(dir + "/sw/spec.toml");
  std::ofstream(dir + "/s1/spec.toml") << spec;
  std::ofstream(dir + "/s1/results.csv") << read_text(dir + "/sw/results.csv")
                                          << "0,0,true,1280,1.000,50,50,0,0,1\n";
  const auto merged = run_cli("sweep merge " + dir + "/s1 --out " + dir + "/m 2>&1 >/dev/null", false);
  INFO(merged.out);
  CHECK(merged.code == 2);
  CHECK(count_lines(merged.out) == 1);
  CHECK_THAT(merged.out, Catch::Contains("merge incomplete: 1 missing cell(s) (first: 1)"));
  fs::remove_all(dir);
}

TEST_CASE("small inconsistencies: shard numbers as integers are read, long values quoted short",
          "[reliability][consistency]") {
  const std::string dir = nlinkrl::test::fresh_dir("reli", "small", true);
  std::ofstream(dir + "/spec.toml") << "[sweep]\ncases = 2\n";
  for (const std::string shard : {"' 1/2'", "+1/2", "1/+2", "'1/2 '", "1/", "/2", "0x1/2", "1/2/3", "3/2", "0/2"})
    check_one_line_error("sweep " + dir + "/spec.toml --dry-run --shard " + shard, "must be i/n with 1 <= i <= n");
  CHECK(run_cli("sweep " + dir + "/spec.toml --dry-run --shard 2/2").code == 0);
  // A 10 MB line of --force-csv: the error quotes its start and its size, not the line.
  std::ofstream(dir + "/long.csv") << std::string(10 * 1024 * 1024, '7') << "x\n";
  const auto r = run_cli("simulate --links 1 --steps 4 --force-csv " + dir + "/long.csv 2>&1 >/dev/null", false);
  CHECK(r.code == 2);
  CHECK(count_lines(r.out) == 1);
  CHECK(r.out.size() < 400);
  CHECK_THAT(r.out, Catch::Contains("(10485761 bytes)"));
  fs::remove_all(dir);
}

TEST_CASE("inputs are regular files within a cap: a FIFO or a device is one line, never a hang",
          "[reliability][inputs]") {
  const std::string dir = nlinkrl::test::fresh_dir("reli", "regular", true);
  const std::string fifo = dir + "/fifo.pt";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  // `timeout` turns a hang into exit 124, so the test fails instead of stalling.
  const std::string regular = "it is not a regular file (a FIFO, device or socket)";
  const auto r = run_cli("--version >/dev/null; timeout 20 " NLINKRL_BINARY " eval " + fifo + " 2>&1 >/dev/null; echo rc=$?", false);
  INFO(r.out);
  CHECK_THAT(r.out, Catch::Contains(regular));
  CHECK_THAT(r.out, Catch::EndsWith("rc=2\n"));
  check_one_line_error("simulate --links 1 --steps 4 --force-csv /dev/zero", regular);
  check_one_line_error("sweep /dev/zero --dry-run", regular);
  check_one_line_error("train --config /dev/zero --max-steps 1280 --quiet --out " + dir + "/r", regular);
  check_one_line_error("zone " + kPolicyIn + " --grid 3 --out " + dir + "/z --overlay /dev/zero", regular);
  check_one_line_error("animate " + kPolicyIn + " --out " + dir + "/a.gif --compare /dev/zero", regular);
  // The cap, checked before a byte is read.
  std::ofstream(dir + "/eleven") << "01234567890";
  CHECK(nlinkrl::read_file(dir + "/eleven", 11) == "01234567890");
  CHECK_THROWS_WITH(nlinkrl::read_file(dir + "/eleven", 10), Catch::Contains("it has 11 bytes, over the limit"));
  fs::remove_all(dir);
}

TEST_CASE("a failing drawing script or benchmark filter: one line on stderr, nothing on stdout",
          "[reliability][stdout]") {
  const std::string dir = nlinkrl::test::fresh_dir("reli", "stdout", true);
  std::ofstream(dir + "/raises.py") << "import sys\nprint('noise on stdout')\nraise RuntimeError('boom')\n";
  // stdout alone, then stderr alone.
  const std::string zone = "zone " + kPolicyIn + " --grid 3 --tests-per-cell 1 --n-eval 50 --out " + dir +
                           "/z --plot-script " + dir + "/raises.py";
  const auto out = run_cli(zone + " 2>/dev/null", false);
  CHECK(out.code == 2);
  CHECK(out.out.find("Traceback") == std::string::npos);
  CHECK(out.out.find("noise on stdout") == std::string::npos);
  const auto err = run_cli(zone + " 2>&1 >/dev/null", false);
  INFO(err.out);
  CHECK(count_lines(err.out) == 1);
  CHECK_THAT(err.out, Catch::Contains("no zone.png: raises.py: RuntimeError: boom"));
  const auto bench = run_cli("bench env --filter '[' --repetitions 1", false);
  CHECK(bench.code == 2);
  CHECK(bench.out.empty());
  check_one_line_error("bench env --filter '[' --repetitions 1", "--filter '[' is not a valid regular expression");
  fs::remove_all(dir);
}

// Issue 38 class 6: under an address-space limit OpenBLAS's allocator used to retry forever at
// 100 % CPU (and LibTorch's thread pool to wait for a thread it could not start). Now the room
// is checked first (util/threads.cpp, when LibTorch's plugin is loaded): one line and exit 2,
// or the command runs; never a spin. Timeout 60 marks a spin.
TEST_CASE("an address-space limit is one line or a run, never a spin", "[reliability][inputs][ulimit]") {
#ifdef NLINKRL_TEST_SANITIZED
  WARN("skipped in the sanitized build: ASan's shadow memory cannot start under ulimit -v");
  return;
#endif
  const std::string dir = nlinkrl::test::fresh_dir("rel", "ulimit", true);
  int refused = 0;
  // The commands on the fast path do not load LibTorch (nor OpenBLAS), so they run under all
  // three limits; --torchscript loads its plugin, whose loader checks the room once LibTorch
  // is mapped (it needs about 750 MB, the limits below bracket that).
  for (const char* limit : {"600000", "700000", "800000", "900000", "1200000"}) {
    for (const std::string& cmd : {"eval " + kPolicyIn + " --tests 2 --n-eval 50",
                                   "eval " + kPolicyIn + " --tests 2 --n-eval 50 --torchscript",
                                   "zone " + kPolicyIn + " --grid 2 --tests-per-cell 1 --n-eval 50 --no-plot --out " + dir + "/z",
                                   "animate " + kPolicyIn + " --seconds 0.2 --fps 5 --out " + dir + "/a.gif"}) {
      const std::string shell = std::string("ulimit -v ") + limit + "; exec timeout 60 " + NLINKRL_BINARY + " " + cmd;
      nlinkrl::test::CliResult r{-1, ""};
      FILE* pipe = popen(("bash -c '" + shell + "' 2>&1").c_str(), "r");
      REQUIRE(pipe != nullptr);
      char buf[4096];
      for (size_t n; (n = fread(buf, 1, sizeof buf, pipe)) > 0;) r.out.append(buf, n);
      const int status = pclose(pipe);
      r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      INFO(shell << "\n" << r.out);
      CHECK(r.code != 124);  // timeout: the spin
      if (r.code == 2) {
        CHECK(count_lines(r.out) == 1);
        // Short of room for the buffers, or (lower still) for LibTorch's libraries themselves.
        CHECK_THAT(r.out, Catch::StartsWith("nlinkrl: error: the address-space limit (ulimit -v ") ||
                              Catch::Contains("cannot be loaded: "));
        ++refused;
      } else {
        CHECK(r.code == 0);
      }
    }
  }
  CHECK(refused >= 2);  // 600000 and 700000 with --torchscript (the spin without the check)
}

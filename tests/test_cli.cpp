// The nlinkrl executable as a user runs it: output format and exit codes.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <sys/wait.h>

#include <catch2/catch.hpp>

namespace {

struct Result {
  int code;
  std::string out;
};

Result run(const std::string& args) {
  const std::string cmd = std::string(NLINKRL_BINARY) + " " + args + " 2>&1";
  Result r{-1, ""};
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST_CASE("simulate prints the trajectory as CSV", "[cli][simulate]") {
  const auto r = run("simulate --links 2 --state=0,0.05,0,0,0,0 --steps 10");
  REQUIRE(r.code == 0);
  CHECK(r.out.rfind("t,x,phi1,phi2,xdot,phi1dot,phi2dot\n0,0,0.05,0,0,0,0\n", 0) == 0);
  CHECK(lines(r.out) == 12);  // header, t = 0, 10 steps
  CHECK(r.out.find("\n0.2,") != std::string::npos);  // last row at t = 10 * 0.02 s
}

TEST_CASE("simulate follows a force file", "[cli][simulate]") {
  const std::string path = "/tmp/nlinkrl-test-forces-" + std::to_string(::getpid()) + ".csv";
  std::ofstream(path) << "1.0\n1.0\n-2.5\n";
  const auto r = run("simulate --force-csv " + path);
  CHECK(r.code == 0);
  CHECK(lines(r.out) == 5);  // steps default to the file's length
  const auto push = run("simulate --force 1 --steps 2"), pull = run("simulate --force -1 --steps 2");
  CHECK(push.out != pull.out);
  CHECK(run("simulate --force-csv " + path + " --steps 10").code == 2);  // more steps than forces
  std::remove(path.c_str());
}

TEST_CASE("simulate rejects bad input with one line and exit code 2", "[cli][simulate][errors]") {
  for (const char* args : {"simulate --links 1 --state 0,0,0", "simulate --state=0,abc,0,0",
                                  "simulate --force-csv /nonexistent/forces.csv", "simulate --links 0",
                                  "simulate --steps nope", "simulate --force nan"}) {
    const auto r = run(args);
    INFO(args << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error:", 0) == 0);
  }
}

TEST_CASE("friction law, integrator and time limit flags: validated, recorded, used", "[cli][train][eval][errors]") {
  const std::string dir = "/tmp/nlinkrl-test-variants-" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  const std::string train = "train --links 1 --max-steps 10 --quiet --out /nonexistent/never ";
  const std::pair<std::string, const char*> bad[] = {
      {train + "--friction 0.01 --friction-law cubic", "--friction-law"},
      {train + "--friction 0.01 --friction-eps 0", "friction smoothing eps must be > 0"},
      {train + "--friction 0.01 --friction-eps nan", "friction smoothing eps must be > 0"},
      {train + "--friction-eps 0.05", "--friction-eps applies only with joint friction"},
      {train + "--integrator euler", "--integrator"},
      {train + "--rho-inf 0.5", "--rho-inf applies only with --integrator generalized-alpha"},
      {train + "--integrator generalized-alpha --rho-inf 1.5", "rho_inf must be in [0, 1]"},
      {train + "--time-limit maybe", "--time-limit"},
      {"simulate --friction 0.01 --friction-law cubic", "--friction-law"},
      {"simulate --friction-law linear", "--friction-law applies only with joint friction"}};
  for (const auto& [args, what] : bad) {
    const auto r = run(args);
    INFO(args << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error:", 0) == 0);
    CHECK(r.out.find(what) != std::string::npos);
  }
  CHECK(lines(run("simulate --integrator generalized-alpha --rho-inf 0.8 --steps 5").out) == 7);

  // A training with every new option: config.toml and the policy carry them to eval.
  const auto t = run("train --links 1 --seed 0 --max-steps 1280 --quiet --out " + dir +
                     " --integrator generalized-alpha --rho-inf 0.8 --time-limit off"
                     " --friction 0.01 --friction-law linear --friction-eps 0.02");
  REQUIRE(t.code == 0);
  std::ifstream in(dir + "/config.toml");
  const std::string config((std::istreambuf_iterator<char>(in)), {});
  for (const char* line : {"integrator = 'generalized-alpha'", "rho_inf = 0.8", "time_limit = false",
                           "friction_law = 'linear'", "friction_eps = 0.02"}) {
    INFO(line);
    CHECK(config.find(line) != std::string::npos);
  }
  const auto e = run("eval " + dir + "/policy.pt --tests 1 --n-eval 50 --json");
  INFO(e.out);
  CHECK(e.code == 0);
  CHECK(e.out.find("f_rel = 0.01 (linear law), generalized-alpha rho_inf = 0.8") != std::string::npos);
  // Flags override the policy's model; one that would be ignored is an error.
  const auto rk4 = run("eval " + dir + "/policy.pt --tests 1 --n-eval 50 --json --integrator rk4");
  CHECK(rk4.code == 0);
  CHECK(rk4.out.find("generalized-alpha") == std::string::npos);
  CHECK(run("eval " + dir + "/policy.pt --tests 1 --integrator rk4 --rho-inf 0.5").code == 2);
  std::filesystem::remove_all(dir);
}

TEST_CASE("every command has --help", "[cli]") {
  for (const char* cmd : {"", "simulate", "train", "eval", "zone", "lqr", "sweep", "sweep merge", "bench",
                          "bench env", "bench ppo"}) {
    const auto r = run(std::string(cmd) + " --help");
    INFO(cmd);
    CHECK(r.code == 0);
    CHECK(r.out.find("Usage") != std::string::npos);
  }
}

TEST_CASE("eval rejects a missing or corrupt policy with one line", "[cli][eval][errors]") {
  const std::string path = "/tmp/nlinkrl-test-corrupt-" + std::to_string(::getpid()) + ".pt";
  std::ofstream(path) << "PK\x03\x04 not really a zip";
  for (const std::string& args : {"eval " + path, std::string("eval /nonexistent/policy.pt")}) {
    const auto r = run(args);
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
  }
  std::remove(path.c_str());
}

TEST_CASE("train rejects curriculum flags the curriculum would ignore", "[cli][train][errors][curriculum]") {
  // Each of these used to train with the flag silently dropped; the error names the flag.
  const std::pair<const char*, const char*> cases[] = {
      {"--cl-factor 0.5", "--cl-factor"},
      {"--cl-decay-steps 7000", "--cl-decay-steps"},
      {"--cl-damping 0.2", "--cl-damping"},
      {"--cl-values 1,0.8 --cl-adaptive --cl-decay-steps 7000", "--cl-decay-steps"},
      {"--cl-values 1,0.8 --cl-adaptive --cl-function linear", "--cl-function"},
      {"--cl-values 1,0.8 --cl-decay-steps 7000 --cl-min-step 0.6", "--cl-min-step"},
      {"--cl-values 1,0.8 --cl-decay-steps 7000 --cl-floor 0.1", "--cl-floor"},
      {"--cl-schedule 1,8@5000 --cl-decay-steps 7000", "--cl-decay-steps"}};
  for (const auto& [flags, name] : cases) {
    const auto r = run(std::string("train --links 1 --max-steps 10 --quiet --out /nonexistent/never ") + flags);
    INFO(flags << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error:", 0) == 0);
    CHECK(r.out.find(name) != std::string::npos);
  }
}

// A training is a function of its config and seed on every machine: the same run under every
// BLAS kernel OpenBLAS can pick, every ATen CPU dispatch and the non-FMA variants of glibc's
// libm gives the same progress.csv (apart from wall times) and the same policy bytes. The
// golden rows pin the first rollouts of a 1-link and a 2-link training, so that a change of
// results is always a visible decision (re-made with tools/golden.sh, and said so in the commit).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include <sys/wait.h>

#include <catch2/catch.hpp>

#include "repeats.hpp"
#include "temp_dir.hpp"

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// progress.csv without its two wall-clock columns (wall_s, steps_per_s: the last two).
std::string progress_without_times(const std::string& path) {
  std::istringstream in(slurp(path));
  std::string line, out;
  while (std::getline(in, line)) {
    for (int cut = 0; cut < 2; ++cut) line = line.substr(0, line.rfind(','));
    out += line + "\n";
  }
  return out;
}

int train(const std::string& env, const std::string& args, const std::string& dir) {
  const std::string cmd = env + " " + NLINKRL_BINARY + " train --quiet " + args + " --out " + dir + " >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool cpu_has(const std::string& flag) {
  std::istringstream in(slurp("/proc/cpuinfo"));
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("flags", 0) == 0) return (line + " ").find(" " + flag + " ") != std::string::npos;
  return false;
}

}  // namespace

TEST_CASE("the same training on every BLAS kernel, ATen dispatch and libm variant", "[determinism][train]") {
  // env -u: the machine's own OPENBLAS_CORETYPE must not decide the reference run.
  std::vector<std::string> variants = {"env -u OPENBLAS_CORETYPE", "OPENBLAS_CORETYPE=Prescott",
                                       "OPENBLAS_CORETYPE=Nehalem", "ATEN_CPU_CAPABILITY=default",
                                       "GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX"};
  if (cpu_has("avx2")) {
    variants.push_back("OPENBLAS_CORETYPE=Haswell");
    variants.push_back("OPENBLAS_CORETYPE=Zen");
  }
  if (cpu_has("avx512f")) variants.push_back("OPENBLAS_CORETYPE=SkylakeX");
  // The sanitized pass checks the reference against one BLAS kernel and the libm variant only
  // (tests/repeats.hpp).
  if (nlinkrl::test::kSanitized) variants = {variants[0], variants[1], variants[4]};
  const std::string base = nlinkrl::test::fresh_dir("determinism", "kernels", true);
  std::string progress0, policy0;
  int compared = 0;
  for (size_t v = 0; v < variants.size(); ++v) {
    const std::string dir = base + "/v" + std::to_string(v);
    INFO(variants[v]);
    REQUIRE(train(variants[v], "--links 1 --seed 3", dir) == 0);
    const std::string progress = progress_without_times(dir + "/progress.csv");
    const std::string policy = slurp(dir + "/policy.pt");
    REQUIRE(progress.size() > 200);  // guard: a real run with several rollouts
    REQUIRE(policy.size() > 1000);
    if (v == 0) {
      progress0 = progress;
      policy0 = policy;
      continue;
    }
    CHECK(progress == progress0);
    CHECK(policy == policy0);
    ++compared;
  }
  CHECK(compared >= nlinkrl::test::repeats(4, 2));
  std::filesystem::remove_all(base);
}

TEST_CASE("the same training with the SSE2 and the AVX2 kernels (and AVX-512 where the CPU has it)", "[determinism][train]") {
  // The two widths of util/fixed_dense compute the same sums lane for lane. Trainings that take
  // every path: 3 links with the robust preset (8 inputs: the direct path; normalised
  // observations, evaluations), 2 links discrete with a 3 x 24 ReLU actor (6 inputs: the padded
  // path; widths that are no multiple of 8).
  if (!cpu_has("avx2")) {
    WARN("this CPU has no AVX2: only the SSE2 kernels run here");
    return;
  }
  const std::string base = nlinkrl::test::fresh_dir("determinism", "widths", true);
  std::ofstream(base + "/relu.toml") << "[ppo]\nactor_layers = 3\nactor_hidden = 24\nactivation = \"relu\"\n";
  for (const std::string& args : std::vector<std::string>{"--links 3 --seed 4 --config " NLINKRL_SOURCE_DIR "/tools/experiments/robust/history/presets/robust_round2.toml --max-steps 12288",
                                 "--links 2 --seed 1 --action discrete --max-steps 6144 --config " + base + "/relu.toml"}) {
    INFO(args);
    // AVX-512 (where the CPU has it) also runs the evaluations' dynamics eight copies at a time.
    const char* const widths[] = {"sse2", "avx2", "avx512"};
    const int n_widths = cpu_has("avx512f") ? 3 : 2;
    std::string progress[3], policy[3];
    for (int w = 0; w < n_widths; ++w) {
      const std::string dir = base + "/w" + std::to_string(w);
      REQUIRE(train(std::string("NLINKRL_KERNELS=") + widths[w], args, dir) == 0);
      progress[w] = progress_without_times(dir + "/progress.csv");
      policy[w] = slurp(dir + "/policy.pt");
      REQUIRE(progress[w].size() > 200);  // guard: a real run with several rollouts
      REQUIRE(policy[w].size() > 1000);
      std::filesystem::remove_all(dir);
    }
    for (int w = 1; w < n_widths; ++w) {
      INFO(widths[w] << " against sse2");
      CHECK(progress[w] == progress[0]);
      CHECK(policy[w] == policy[0]);
    }
  }
  std::filesystem::remove_all(base);
}

TEST_CASE("golden rows: the first rollouts of a 1-link and a 2-link training", "[determinism][golden]") {
  const std::string base = nlinkrl::test::fresh_dir("determinism", "golden", true);
  for (const auto& [name, args] : {std::pair<std::string, std::string>{"1link", "--links 1 --seed 0 --max-steps 4096"},
                                   {"2link", "--links 2 --seed 0 --max-steps 4096"}}) {
    INFO(name);
    const std::string dir = base + "/" + name;
    REQUIRE(train("", args, dir) == 0);
    const std::string golden = slurp(std::string(NLINKRL_SOURCE_DIR) + "/tests/golden/progress_" + name + "_seed0.csv");
    REQUIRE(golden.size() > 100);
    CHECK(progress_without_times(dir + "/progress.csv") == golden);
  }
  std::filesystem::remove_all(base);
}

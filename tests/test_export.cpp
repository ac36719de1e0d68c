// `nlinkrl export`: the C99 header compiles with gcc and clang under -Werror, needs nothing
// beyond <math.h> (no allocation), and computes the policy's forces on 10 000 states: the
// float variant the Eigen fast path's bits, the double variant the same network in double
// within 1e-9 relative; the ONNX export gives the fast path's forces in a numpy evaluator of
// its graph. PPO (continuous, discrete, ReLU, normalised inputs) and LQR files.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include <fmt/format.h>

#include "cli_run.hpp"
#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/actor_export.hpp"
#include "nlinkrl/util/threads.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;

namespace {

namespace fs = std::filesystem;

// A shell command's exit code and output (stdout + stderr).
test::CliResult export_test_shell(const std::string& cmd) {
  test::CliResult r{-1, ""};
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// States of four scales: mostly the linear region, and the clamp (or both sides of the argmax).
Eigen::MatrixXd export_test_states(int rows, int dim, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const double scales[] = {0.01, 0.03, 0.1, 5.0};
  Eigen::MatrixXd s(rows, dim);
  for (int r = 0; r < rows; ++r) {
    std::uniform_real_distribution<double> u(-scales[r % 4], scales[r % 4]);
    for (int c = 0; c < dim; ++c) s(r, c) = u(rng);
  }
  return s;
}

// The network in double with Eigen's products and std::tanh, from the double state: what
// the header's double variant computes, by another code path.
Eigen::VectorXd export_test_double_forces(const MlpController& c, const Eigen::MatrixXd& states) {
  Eigen::MatrixXd h = states.transpose();
  if (const auto& n = c.input_norm())
    for (Eigen::Index k = 0; k < h.cols(); ++k)
      for (Eigen::Index i = 0; i < h.rows(); ++i)
        h(i, k) = std::clamp((h(i, k) - n->mean[i]) / n->std_dev[i], -n->clip, n->clip);
  const auto& layers = c.layers();
  for (size_t i = 0; i < layers.size(); ++i) {
    Eigen::MatrixXd z = layers[i].weight.cast<double>() * h;
    z.colwise() += layers[i].bias.cast<double>();
    if (i + 1 == layers.size()) h = z;
    else if (c.activation() == Activation::kRelu) h = z.cwiseMax(0.0);
    else h = z.array().tanh();
  }
  const MlpHead& head = c.head();
  Eigen::VectorXd f(states.rows());
  for (int k = 0; k < f.size(); ++k)
    f[k] = head.kind == MlpHead::Kind::kArgmax
               ? (h(1, k) > h(0, k) ? double(head.scale) : -double(head.scale))
               : std::clamp(h(0, k), -double(head.limit), double(head.limit)) * double(head.scale);
  return f;
}

// Reads states from argv[1] (D numbers a line), writes both variants' forces to stdout.
std::string export_test_driver(int dim) {
  return fmt::format(
      "#include <stdio.h>\n#include \"policy.h\"\n"
      "int main(int argc, char **argv) {{\n"
      "  double s[{0}], f;\n  float sf[{0}], ff;\n  int i;\n"
      "  FILE *in = argc > 1 ? fopen(argv[1], \"r\") : NULL;\n"
      "  if (!in) return 3;\n"
      "  for (;;) {{\n"
      "    for (i = 0; i < {0}; ++i) if (fscanf(in, \"%lf\", &s[i]) != 1) {{ fclose(in); return i == 0 ? 0 : 4; }}\n"
      "    for (i = 0; i < {0}; ++i) sf[i] = (float)s[i];\n"
      "    nlinkrl_policy(s, &f);\n    nlinkrl_policy_f(sf, &ff);\n"
      "    printf(\"%.17g %.17g\\n\", f, (double)ff);\n"
      "  }}\n}}\n",
      dim);
}

struct ExportCase {
  std::string name, path;
};

// The shipped files plus generated ones for what they lack: a discrete head and a ReLU network.
std::vector<ExportCase> export_test_cases(const std::string& dir) {
  const std::string models = std::string(NLINKRL_SOURCE_DIR) + "/models/";
  std::vector<ExportCase> cases = {{"ppo_2link (2x64 tanh)", models + "ppo_2link.pt"},
                                   {"robust_3link (normalised inputs)", models + "robust_3link.pt"},
                                   {"lqr_2link (linear gain)", models + "lqr_2link.pt"},
                                   {"lqr_1link", models + "lqr_1link.pt"}};
  const TrainConfig two = TrainConfig::defaults(2);
  const PendulumModel model(two.model, two.task);
  const double fmax = model.task().force_max;
  {
    ActorCritic discrete(model.state_dim(), 64, true, 0.0, 5);
    {  // logits of order one, so that both actions occur
      torch::NoGradGuard g;
      weight_view(discrete, discrete.actor_layers().back()).mul_(100.0f);
    }
    save_policy(dir + "/discrete.pt", actor_module(discrete, fmax), policy_meta(model, "ppo", "discrete"));
    cases.push_back({"discrete 2-link", dir + "/discrete.pt"});
  }
  {
    const NetworkShape shape{3, 32, 2, 64, Activation::kRelu};
    ActorCritic relu(model.state_dim(), shape, false, 0.0, 6);
    {
      torch::NoGradGuard g;
      weight_view(relu, relu.actor_layers().back()).mul_(100.0f);
    }
    auto meta = policy_meta(model, "ppo", "continuous");
    record_network(meta, shape);
    save_policy(dir + "/relu.pt", actor_module(relu, fmax), meta);
    cases.push_back({"ReLU 3x32", dir + "/relu.pt"});
  }
  return cases;
}

}  // namespace

TEST_CASE("export --format c: the header compiles and gives the fast path's forces", "[export][cli]") {
  use_threads(1);
  const std::string dir = test::fresh_dir("export", "c", true);
  for (const ExportCase& c : export_test_cases(dir)) {
    INFO(c.name);
    const ScriptPolicy loaded = load_script_policy(c.path);
    std::string why;
    const auto fast = extract_mlp(loaded, &why);
    INFO(why);
    REQUIRE(fast != nullptr);
    const int dim = fast->inputs();
    const double fmax = model_from_meta(loaded.meta).task().force_max;

    const std::string work = dir + "/" + fs::path(c.path).stem().string();
    fs::create_directories(work);
    const auto r = test::run_cli(fmt::format("export {} --format c --out {}/policy.h", c.path, work));
    INFO(r.out);
    REQUIRE(r.code == 0);
    const std::string header = test::read_text(work + "/policy.h");
    CHECK(header.find("#include <math.h>") != std::string::npos);
    CHECK(header.find("#include <stdlib.h>") == std::string::npos);
    CHECK(header.find("malloc") == std::string::npos);

    const Eigen::MatrixXd states = export_test_states(10000, dim, 36);
    {
      std::string text;
      for (int i = 0; i < states.rows(); ++i) {
        for (int k = 0; k < dim; ++k) text += fmt::format("{:.17g} ", states(i, k));
        text += "\n";
      }
      std::FILE* out = std::fopen((work + "/states.txt").c_str(), "w");
      REQUIRE(out != nullptr);
      std::fwrite(text.data(), 1, text.size(), out);
      std::fclose(out);
      out = std::fopen((work + "/driver.c").c_str(), "w");
      REQUIRE(out != nullptr);
      const std::string driver = export_test_driver(dim);
      std::fwrite(driver.data(), 1, driver.size(), out);
      std::fclose(out);
    }
    Eigen::VectorXd fast_f;
    fast->forces(states, fast_f);
    const Eigen::VectorXd exact = export_test_double_forces(*fast, states);
    // The states reach both signs and, for the continuous heads, both the clamp and the linear range.
    CHECK(fast_f.minCoeff() < 0);
    CHECK(fast_f.maxCoeff() > 0);
    const auto at_limit = (fast_f.array().abs() == fmax).count();
    if (fast->head().kind == MlpHead::Kind::kClamp) {
      CHECK(at_limit > 0);
      CHECK(fast_f.size() - at_limit >= fast_f.size() / 5);
    }

    // The last two with the GNU dialect's defaults and this CPU's fused multiply-adds: the header
    // must switch contraction off itself.
    for (const std::string cc : {"gcc -std=c99 -Wall -Wextra -Werror -pedantic -O2",
                                 "clang -std=c99 -Wall -Wextra -Werror -pedantic -O2",
                                 "gcc -std=gnu99 -Wall -Wextra -Werror -O3 -march=native",
                                 "clang -std=gnu99 -Wall -Wextra -Werror -O3 -march=native"}) {
      INFO(cc);
      const auto build = export_test_shell(fmt::format("cd {0} && {1} -o driver driver.c -lm", work, cc));
      INFO(build.out);
      REQUIRE(build.code == 0);
      CHECK(build.out.empty());  // not one warning
      const auto run = export_test_shell(fmt::format("{0}/driver {0}/states.txt", work));
      REQUIRE(run.code == 0);
      std::istringstream lines(run.out);
      double worst_rel = 0, worst_float = 0;
      int rows = 0, float_equal = 0;
      for (double d, f; lines >> d >> f; ++rows) {
        REQUIRE(rows < states.rows());
        const double ref = exact[rows];
        worst_rel = std::max(worst_rel, std::fabs(d - ref) / std::max(std::fabs(ref), 1e-12 * fmax));
        worst_float = std::max(worst_float, std::fabs(f - ref));
        float_equal += f == fast_f[rows];
      }
      REQUIRE(rows == states.rows());
      // The double variant: the same network in double, to 1e-9 of the force.
      CHECK(worst_rel <= 1e-9);
      // The float variant: the fast path's own forces, every one of them.
      CHECK(float_equal == rows);
      // ... which are float roundings of the exact function (its error, stated in docs/robustness.md).
      CHECK(worst_float <= 2e-5 * fmax);
      fmt::print("export c {:<34} {:<16}: double vs double reference max rel {:.2g}; float = fast path on {}/{}; "
                 "float vs double max {:.3g} N ({:.3g} of f_cart)\n",
                 c.name, cc.substr(0, cc.find(' ') + 10), worst_rel, float_equal, rows, worst_float, worst_float / fmax);
    }
    // Nothing beyond the C library's math: the object's undefined symbols.
    {
      std::FILE* out = std::fopen((work + "/use.c").c_str(), "w");
      REQUIRE(out != nullptr);
      const std::string use = fmt::format(
          "#include \"policy.h\"\n"
          "void use_double(const double s[{0}], double *f);\nvoid use_float(const float s[{0}], float *f);\n"
          "void use_double(const double s[{0}], double *f) {{ nlinkrl_policy(s, f); }}\n"
          "void use_float(const float s[{0}], float *f) {{ nlinkrl_policy_f(s, f); }}\n",
          dim);
      std::fwrite(use.data(), 1, use.size(), out);
      std::fclose(out);
      const auto obj = export_test_shell(
          fmt::format("cd {} && gcc -std=c99 -Wall -Wextra -Werror -O2 -c use.c -o use.o && nm -u use.o", work));
      INFO(obj.out);
      REQUIRE(obj.code == 0);
      std::istringstream syms(obj.out);
      std::set<std::string> undefined;
      for (std::string kind, name; syms >> kind >> name;) undefined.insert(name);
      for (const auto& s : undefined) CHECK((s == "exp" || s == "fabsf"));
    }
  }
}

TEST_CASE("export --format onnx: the graph gives the fast path's forces", "[export][cli][onnx]") {
  use_threads(1);
  if (export_test_shell("/usr/bin/python3 -c 'import onnx, torch'").code != 0) {
    WARN("python3-onnx or python3-torch missing (tools/setup.sh): ONNX export not checked");
    return;
  }
  const std::string dir = test::fresh_dir("export", "onnx", true);
  for (const ExportCase& c : export_test_cases(dir)) {
    INFO(c.name);
    const ScriptPolicy loaded = load_script_policy(c.path);
    const auto fast = extract_mlp(loaded);
    REQUIRE(fast != nullptr);
    const double fmax = model_from_meta(loaded.meta).task().force_max;
    const std::string work = dir + "/" + fs::path(c.path).stem().string();
    fs::create_directories(work);
    const auto r = test::run_cli(fmt::format("export {} --format onnx --out {}/policy.onnx", c.path, work));
    INFO(r.out);
    REQUIRE(r.code == 0);
    CHECK(r.out.find("onnx.checker passed") != std::string::npos);
    CHECK(r.out.find(work + "/policy.onnx: ONNX") != std::string::npos);  // --out, not the temporary name
    // States and the fast path's forces, as `eval --dump-actions` writes them.
    const Eigen::MatrixXd states = export_test_states(2000, fast->inputs(), 37);
    Eigen::VectorXd f;
    fast->forces(states, f);
    std::string csv = "states...,force\n";
    for (int i = 0; i < states.rows(); ++i) {
      for (int k = 0; k < states.cols(); ++k) csv += fmt::format("{:.17g},", states(i, k));
      csv += fmt::format("{:.17g}\n", f[i]);
    }
    std::FILE* out = std::fopen((work + "/forces.csv").c_str(), "w");
    REQUIRE(out != nullptr);
    std::fwrite(csv.data(), 1, csv.size(), out);
    std::fclose(out);
    const auto check = export_test_shell(fmt::format("/usr/bin/python3 {}/tests/python/check_onnx.py {}/policy.onnx "
                                                     "{}/forces.csv --force-max {:.17g}",
                                                     NLINKRL_SOURCE_DIR, work, work, fmax));
    INFO(check.out);
    CHECK(check.code == 0);
    fmt::print("export onnx {:<34}: {}", c.name, check.out);
  }
  // The checker must be able to fail: the same graph against forces off by 1e-3 f_cart.
  const std::string work = dir + "/ppo_2link";
  const ScriptPolicy loaded = load_script_policy(std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_2link.pt");
  const auto fast = extract_mlp(loaded);
  REQUIRE(fast != nullptr);
  const Eigen::MatrixXd states = export_test_states(50, fast->inputs(), 38);
  Eigen::VectorXd f;
  fast->forces(states, f);
  std::string csv = "states...,force\n";
  for (int i = 0; i < states.rows(); ++i) {
    for (int k = 0; k < states.cols(); ++k) csv += fmt::format("{:.17g},", states(i, k));
    csv += fmt::format("{:.17g}\n", f[i] + (i == 7 ? 0.04 : 0.0));
  }
  std::FILE* out = std::fopen((work + "/wrong.csv").c_str(), "w");
  REQUIRE(out != nullptr);
  std::fwrite(csv.data(), 1, csv.size(), out);
  std::fclose(out);
  const auto bad = export_test_shell(fmt::format(
      "/usr/bin/python3 {}/tests/python/check_onnx.py {}/policy.onnx {}/wrong.csv --force-max 40", NLINKRL_SOURCE_DIR,
      work, work));
  INFO(bad.out);
  CHECK(bad.code == 1);
}

TEST_CASE("export: bad input is one line and exit 2, and --out is left as it was", "[export][cli]") {
  const std::string dir = test::fresh_dir("export", "errors", true);
  const std::string good = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_2link.pt";
  {
    std::FILE* out = std::fopen((dir + "/corrupt.pt").c_str(), "w");
    REQUIRE(out != nullptr);
    std::fputs("PK\x03\x04 not a policy", out);
    std::fclose(out);
    out = std::fopen((dir + "/old.h").c_str(), "w");
    REQUIRE(out != nullptr);
    std::fputs("old\n", out);
    std::fclose(out);
  }
  for (const std::string& args :
       {fmt::format("export {}/missing.pt --out {}/old.h", dir, dir),
        fmt::format("export {}/corrupt.pt --out {}/old.h", dir, dir),
        fmt::format("export {} --format rust --out {}/old.h", good, dir),
        fmt::format("export {} --format onnx --out {}/old.h --opset 3", good, dir),
        fmt::format("export {} --out {}/no/such/folder/policy.h", good, dir),
        fmt::format("export {} --out {}", good, dir), fmt::format("export {}", good)}) {
    INFO(args);
    const auto r = test::run_cli(args);
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(test::count_lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error: ", 0) == 0);
    CHECK(test::read_text(dir + "/old.h") == "old\n");
  }
  const auto help = test::run_cli("export --help");
  CHECK(help.code == 0);
  CHECK(help.out.find("--format") != std::string::npos);
  CHECK(help.out.find("onnx") != std::string::npos);
}

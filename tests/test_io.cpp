// Policy files, checkpoints and configuration: round trips and one-line errors.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/actor_controller.hpp"
#include "nlinkrl/rl/actor_export.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;
namespace fs = std::filesystem;

namespace {

std::string temp_dir(const std::string& name) { return test::fresh_dir("test", name, true); }

std::string write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

std::string one_line(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

struct SavedPolicy {
  std::string path;
  ActorCritic policy;
  PendulumModel model;
};

SavedPolicy save_one(const std::string& dir, int links, bool discrete = false) {
  ModelOptions o;
  o.links = links;
  PendulumModel model(o);
  ActorCritic policy(model.state_dim(), 64, discrete, 0.0, 3);
  {  // make the output layer matter (orthogonal init scales it by 0.01)
    torch::NoGradGuard g;
    weight_view(policy, policy.actor_layers()[2]).mul_(100);
  }
  const std::string path = dir + "/policy.pt";
  save_policy(path, actor_module(policy, model.task().force_max),
              policy_meta(model, "ppo", discrete ? "discrete" : "continuous"));
  return {path, std::move(policy), model};
}

}  // namespace

TEST_CASE("a saved and reloaded controller gives identical forces", "[io][policy]") {
  const std::string dir = temp_dir("policy");
  for (bool discrete : {false, true}) {
    auto saved = save_one(dir, 2, discrete);
    const auto model = saved.model;
    Eigen::MatrixXd states = Eigen::MatrixXd::Random(40, model.state_dim()) * 0.3;
    Eigen::VectorXd before, after, live;
    TorchScriptController in_memory(actor_module(saved.policy, model.task().force_max));
    in_memory.forces(states, before);
    ScriptPolicy loaded = load_script_policy(saved.path);
    TorchScriptController reloaded(loaded.module);
    reloaded.forces(states, after);
    CHECK(before == after);  // bit for bit
    ActorController actor(saved.policy, model.task().force_max);
    actor.forces(states, live);
    CHECK((live - after).cwiseAbs().maxCoeff() < 1e-4);  // Eigen vs LibTorch float paths
    CHECK(after.cwiseAbs().maxCoeff() <= model.task().force_max);
    CHECK(after.cwiseAbs().maxCoeff() > 0.1);  // not a constant zero
    CHECK(loaded.meta["links"] == 2);
    CHECK(loaded.meta["action"] == (discrete ? "discrete" : "continuous"));
    CHECK(model_from_meta(loaded.meta).task().force_max == 40.0);
  }
}

TEST_CASE("policy metadata: friction law, integrator and time limit, version 1 files read as the defaults", "[io][policy]") {
  ModelOptions o;
  o.friction = 0.01;
  o.friction_law = "linear";
  o.friction_eps = 0.02;
  o.integrator = "generalized-alpha";
  o.rho_inf = 0.8;
  TaskParams task = PendulumModel::default_task(1);
  task.time_limit = false;
  const auto meta = policy_meta(PendulumModel(o, task), "ppo", "continuous");
  CHECK(meta["format_version"] == 2);  // a version-1 reader must refuse to simulate it
  const ModelOptions back = model_options_from_meta(meta);
  CHECK(back.friction_law == "linear");
  CHECK(back.friction_eps == 0.02);
  CHECK(back.integrator == "generalized-alpha");
  CHECK(back.rho_inf == 0.8);
  CHECK(back.substeps == 1);
  CHECK_FALSE(task_from_meta(meta).time_limit);
  // The defaults are written as version 1; a file without the new keys is the default model.
  auto old = policy_meta(PendulumModel(ModelOptions{}), "ppo", "continuous");
  CHECK(old["format_version"] == 1);
  for (const char* key : {"friction_law", "integrator", "rho_inf"}) old["model"].erase(key);
  old["task"].erase("time_limit");
  const PendulumModel m = model_from_meta(old);
  CHECK(m.friction_law() == FrictionLaw::kTanh);
  CHECK(m.integrator() == Integrator::kRk4);
  CHECK(m.task().time_limit);
  old["model"]["integrator"] = 3;
  CHECK_THAT(one_line([&] { model_from_meta(old); }), Catch::Contains("lacks a valid model.integrator"));
}

TEST_CASE("bad policy files give one-line errors", "[io][policy][errors]") {
  const std::string dir = temp_dir("badpolicy");
  auto saved = save_one(dir, 1);
  std::ifstream in(saved.path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  REQUIRE(bytes.size() > 1000);

  std::string e = one_line([&] { load_script_policy(dir + "/missing.pt"); });
  CHECK_THAT(e, Catch::Contains("cannot be read"));
  e = one_line([&] { load_script_policy(write_text(dir + "/truncated.pt", bytes.substr(0, bytes.size() / 2))); });
  CHECK_THAT(e, Catch::Contains("not a valid TorchScript file"));
  e = one_line([&] { load_script_policy(write_text(dir + "/garbage.pt", "this is not a zip archive")); });
  CHECK_THAT(e, Catch::Contains("not a valid TorchScript file"));
  for (const std::string& msg : {e}) CHECK(msg.find('\n') == std::string::npos);

  // A module without meta.json is not an nlinkrl policy.
  torch::jit::Module m("Bare");
  m.define("def forward(self, x):\n    return x\n");
  m.save(dir + "/bare.pt");
  CHECK_THAT(one_line([&] { load_script_policy(dir + "/bare.pt"); }), Catch::Contains("no meta.json"));

  // Metadata that claims 2 links on a network made for 1 link.
  ModelOptions two;
  two.links = 2;
  save_policy(dir + "/lying.pt", actor_module(saved.policy, 12.0), policy_meta(PendulumModel(two), "ppo", "continuous"));
  CHECK_THAT(one_line([&] { load_script_policy(dir + "/lying.pt"); }), Catch::Contains("does not map [B, 6]"));

  // The right file for the wrong system.
  const auto loaded = load_script_policy(saved.path);
  CHECK_THAT(one_line([&] { require_links(loaded, 3); }), Catch::Contains("1-link pendulum, not a 3-link"));
  CHECK_NOTHROW(require_links(loaded, 1));
}

TEST_CASE("configuration files: defaults, overrides and one-line errors", "[io][config]") {
  const std::string dir = temp_dir("config");
  const auto good = write_text(dir + "/good.toml",
                               "[model]\nlinks = 2\n[ppo]\nlearning_rate = 3e-4\n[run]\nseed = 9\n");
  const TrainConfig c = TrainConfig::from_toml_file(good);
  CHECK(c.model.links == 2);
  CHECK(c.task.force_max == 40.0);  // task defaults follow the links
  CHECK(c.ppo.learning_rate == 3e-4);
  CHECK(c.seed == 9);
  CHECK(c.rollout_steps() == 1536);

  // The resolved config round-trips.
  const auto resolved = write_text(dir + "/resolved.toml", c.to_toml());
  const TrainConfig r = TrainConfig::from_toml_file(resolved);
  CHECK(r.to_toml() == c.to_toml());

  auto error_of = [&](const std::string& text) {
    return one_line([&] { TrainConfig::from_toml_file(write_text(dir + "/bad.toml", text)); });
  };
  CHECK_THAT(error_of("[ppo]\nlearning_rat = 1e-3\n"), Catch::Contains("unknown key [ppo] learning_rat"));
  CHECK_THAT(error_of("[ppo]\ngamma = 1.5\n"), Catch::Contains("ppo.gamma must be in (0, 1]"));
  CHECK_THAT(error_of("[ppo]\nbatch_size = \"big\"\n"), Catch::Contains("must be an integer"));
  CHECK_THAT(error_of("[task]\nforce_max = -3\n"), Catch::Contains("force range must be > 0"));
  CHECK_THAT(error_of("[nonsense]\nx = 1\n"), Catch::Contains("unknown key [nonsense] x"));
  CHECK_THAT(error_of("[ppo\n"), Catch::Contains("bad.toml:"));
  CHECK_THAT(error_of("[run]\naction = \"both\"\n"), Catch::Contains("continuous or discrete"));
  CHECK_THAT(error_of("[curriculum]\nadaptive_min_step = 0\n"),
             Catch::Contains("curriculum.adaptive_min_step must be in (0, 1), got 0"));
  CHECK_THAT(error_of("[curriculum]\nadaptive_min_step = 0.6\nadaptive_max_step = 0.5\n"),
             Catch::Contains("curriculum.adaptive_max_step must be in [adaptive_min_step 0.6, 1)"));
  CHECK_THAT(error_of("[curriculum]\nadaptive_floor = 1.5\n"),
             Catch::Contains("curriculum.adaptive_floor must be in (0, 1), got 1.5"));

  // The adaptive rule's parameters: defaults from AdaptiveParams, set from the file, and
  // carried through the resolved config.
  const TrainConfig d = TrainConfig::defaults(1);
  CHECK(d.curriculum.adaptive_params == AdaptiveParams{});
  const TrainConfig a = TrainConfig::from_toml_file(write_text(
      dir + "/adaptive.toml",
      "[curriculum]\nvalues = \"1,0.8\"\nadaptive = true\nadaptive_min_step = 0.65\n"
      "adaptive_max_step = 0.85\nadaptive_floor = 0.1\n"));
  CHECK(a.curriculum.adaptive_params.min_step == 0.65);
  CHECK(a.curriculum.adaptive_params.max_step == 0.85);
  CHECK(a.curriculum.adaptive_params.floor == 0.1);
  const TrainConfig a2 = TrainConfig::from_toml_file(write_text(dir + "/adaptive2.toml", a.to_toml()));
  CHECK(a2.curriculum.adaptive_params == a.curriculum.adaptive_params);

  // The test-error criterion: the paper's positions by default, "state" kept, nothing else.
  CHECK(d.eval.test_error == "positions");
  CHECK(d.test_error() == TestError::kPositions);
  const auto keys = TrainConfig::keys();
  CHECK(std::find(keys.begin(), keys.end(), "eval.test_error") != keys.end());
  const TrainConfig s = TrainConfig::from_toml_file(write_text(dir + "/state.toml", "[eval]\ntest_error = \"state\"\n"));
  CHECK(s.test_error() == TestError::kState);
  CHECK_THAT(s.to_toml(), Catch::Contains("test_error = 'state'") || Catch::Contains("test_error = \"state\""));
  CHECK(TrainConfig::from_toml_file(write_text(dir + "/state2.toml", s.to_toml())).test_error() == TestError::kState);
  CHECK(error_of("[eval]\ntest_error = \"velocities\"\n") ==
        "eval.test_error must be positions, state or cart-and-last, got 'velocities'");
  CHECK_THAT(error_of("[eval]\ntest_error = 1\n"), Catch::Contains("[eval] test_error must be a string"));
}

TEST_CASE("policy files record the test-error criterion, older files have none", "[io][policy]") {
  const std::string dir = temp_dir("criterion");
  auto saved = save_one(dir, 1);
  ScriptPolicy p = load_script_policy(saved.path);
  CHECK_FALSE(test_error_from_meta(p.meta).has_value());  // policy_meta alone records nothing
  record_test_error(p.meta, TestError::kState);
  CHECK(p.meta["test_error"] == "state");
  save_policy(dir + "/state.pt", p.module, p.meta);
  CHECK(test_error_from_meta(load_script_policy(dir + "/state.pt").meta) == TestError::kState);
  record_test_error(p.meta, TestError::kPositions);
  CHECK(test_error_from_meta(p.meta) == TestError::kPositions);

  p.meta["test_error"] = "both";
  save_policy(dir + "/bad.pt", p.module, p.meta);
  CHECK(one_line([&] { load_script_policy(dir + "/bad.pt"); }) ==
        "policy metadata test_error must be positions, state or cart-and-last, got 'both'");
  p.meta["test_error"] = 3;
  CHECK_THAT(one_line([&] { test_error_from_meta(p.meta); }), Catch::Contains("not a string"));
}

// tests/fuzz/regressions/policy_meta: inputs fuzz_policy_meta found escaping as json::type_error
// (the CLI's "internal error", exit 1) instead of a one-line UserError.
TEST_CASE("fuzz regressions: a meta.json of the wrong shape is a one-line UserError", "[io][policy][errors]") {
  int inputs = 0;
  for (const auto& e : std::filesystem::directory_iterator(NLINKRL_SOURCE_DIR "/tests/fuzz/regressions/policy_meta")) {
    std::ifstream in(e.path(), std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    INFO(e.path().string() << ": " << text);
    CHECK_THROWS_AS(nlinkrl::parse_policy_meta(text, "fuzz.pt"), nlinkrl::UserError);
    ++inputs;
  }
  CHECK(inputs >= 3);
}

// Every integer nlinkrl reads back from its own JSON goes through json_integer_as: a float, a
// fraction or a value the type cannot hold is a one-line UserError, never a conversion (3.3e81
// into an int is undefined; fuzz_policy_meta found it in meta.json's format_version).
TEST_CASE("JSON integers: only whole numbers the type holds are read", "[io][errors]") {
  using nlohmann::json;
  CHECK(json_integer_as<int>(json(7), "x") == 7);
  CHECK(json_integer_as<int>(json(-2147483648LL), "x") == -2147483648LL);
  CHECK(json_integer_as<long>(json(9223372036854775807ULL), "x") == 9223372036854775807L);  // parsed as unsigned
  CHECK(json_integer_as<std::uint8_t>(json(255), "x") == 255);
  CHECK_THROWS_WITH(json_integer_as<int>(json::parse("3.33333e81"), "meta.format_version"),
                    "meta.format_version = 3.33333e+81 is not a whole number in -2147483648..2147483647");
  CHECK_THROWS_WITH(json_integer_as<int>(json(2.0), "x"), Catch::Contains("not a whole number"));  // 2.0 is a float
  CHECK_THROWS_WITH(json_integer_as<int>(json(4294967297LL), "x"), Catch::Contains("4294967297 is not"));
  CHECK_THROWS_WITH(json_integer_as<long>(json(18446744073709551615ULL), "x"), Catch::Contains("is not"));
  CHECK_THROWS_WITH(json_integer_as<std::uint8_t>(json(256), "x"), "x = 256 is not a whole number in 0..255");
  CHECK_THROWS_WITH(json_integer_as<std::uint8_t>(json(-1), "x"), Catch::Contains("-1 is not"));
  CHECK_THROWS_WITH(json_integer_as<int>(json("2"), "x"), Catch::Contains("\"2\" is not"));
  CHECK_THROWS_WITH(json_integer_as<int>(json(true), "x"), Catch::Contains("true is not"));
  CHECK(json_integers_as<int>(json::parse("[1, -2, 3]"), "v") == std::vector<int>{1, -2, 3});
  CHECK_THROWS_WITH(json_integers_as<int>(json::parse("[1, 2.5]"), "v"), Catch::Contains("v[1] = 2.5 is not"));
  CHECK_THROWS_WITH(json_integers_as<int>(json(3), "v"), "v is not an array");
}

// The task table's two sizes are not the model's: n_learn is the training's budget, n_test the
// evaluation protocol's; config files keep them under [task], as the paper's rows do.
TEST_CASE("n_learn belongs to the training config, n_test to the evaluation protocol", "[io][config]") {
  const std::string dir = temp_dir("sizes");
  for (int links : {1, 2, 3, 4}) {
    INFO(links << " links");
    const TrainConfig d = TrainConfig::defaults(links);
    CHECK(d.n_learn == (links == 1 ? 80000 : links == 2 ? 150000 : 350000));  // DESIGN's task table
    CHECK(d.eval.n_test == (links < 3 ? 50 : 70));
    CHECK(d.budget() == d.n_learn);
    ModelOptions o;
    o.links = links;
    CHECK(EvalProtocol::of(PendulumModel(o)).n_test == d.eval.n_test);
  }
  const TrainConfig c = TrainConfig::from_toml_file(
      write_text(dir + "/sizes.toml", "[model]\nlinks = 3\n[task]\nn_learn = 1234567\nn_test = 9\n"));
  CHECK(c.n_learn == 1234567);
  CHECK(c.budget() == 1234567);
  CHECK(c.eval.n_test == 9);
  CHECK(TrainConfig::from_toml_file(write_text(dir + "/resolved.toml", c.to_toml())).to_toml() == c.to_toml());
  auto error_of = [&](const std::string& text) {
    return one_line([&] { TrainConfig::from_toml_file(write_text(dir + "/bad.toml", text)); });
  };
  CHECK(error_of("[task]\nn_learn = 0\n") == "task.n_learn must be in 1..10^12, got 0");
  CHECK(error_of("[task]\nn_test = 0\n") == "task.n_test must be in 1..1000000, got 0");
  CHECK_THAT(error_of("[task]\nn_test = 4294967346\n"), Catch::Contains("out of range"));

  // A policy file records the n_test it was judged by; eval's default follows it; a file
  // without one gets the paper's for its N.
  ModelOptions three;
  three.links = 3;
  const PendulumModel model(three);
  CHECK(n_test_from_meta(policy_meta(model, "ppo", "continuous", 9)) == 9);
  auto meta = policy_meta(model, "ppo", "continuous");
  CHECK(n_test_from_meta(meta) == 70);
  meta["task"].erase("n_test");
  CHECK(n_test_from_meta(meta) == 70);
  meta["task"]["n_test"] = 0;
  CHECK(one_line([&] { n_test_from_meta(meta); }) == "policy metadata task.n_test = 0 is not in 1..1000000");
}

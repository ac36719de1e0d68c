// The [ppo] network and schedule options: the schedules' values (hand-worked) and that the
// update takes them, a resumed run with linear schedules equals the uninterrupted one, a
// trained non-default network reaches policy.pt and its fast forward, and the options' config
// errors are one line.
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"

#include "cli_run.hpp"
#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/ppo.hpp"
#include "nlinkrl/rl/ppo_schedule.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/threads.hpp"
#include "progress_rows.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;
namespace fs = std::filesystem;

namespace {

std::string netopt_dir(const std::string& name, bool create = false) {
  return test::fresh_dir("netopt", name, create);
}

// A rollout of random transitions whose recorded log-probabilities are not the network's: the
// ratios fall on both sides of the clip, so the clip range changes the update.
RolloutBuffer random_rollout(int dim) {
  RolloutBuffer b(256, 1, dim, 1);
  std::mt19937_64 rng(4);
  std::normal_distribution<float> n(0.0f, 1.0f);
  for (int t = 0; t < 256; ++t) {
    for (int i = 0; i < dim; ++i) b.obs_row()[i] = 0.3f * n(rng);
    b.action_row()[0] = n(rng);
    const double reward = 1.0 + 0.1 * n(rng);
    const unsigned char start = t == 0;
    const float value = 0.1f * n(rng), log_prob = -1.0f + 0.5f * n(rng);
    b.add(&reward, &start, &value, &log_prob);
  }
  const float last_value = 0.0f;
  const unsigned char last_done = 0;
  b.compute_returns_and_advantages(&last_value, &last_done, 0.99, 0.95);
  return b;
}

// The parameters after one update of a fresh network at progress_remaining.
torch::Tensor updated(const PpoConfig& c, double remaining) {
  ActorCritic policy(4, NetworkShape::of(c), false, 0.0, 3);
  Ppo ppo(policy, c);
  std::mt19937_64 rng(5);
  ppo.update(random_rollout(4), rng, remaining);
  return params_view(policy).clone();
}

std::vector<std::vector<std::string>> rows_of(const std::string& dir) { return test::progress_cells(dir); }

}  // namespace

TEST_CASE("linear schedules: value x (1 - timesteps / budget), hand-worked", "[ppo][schedule]") {
  CHECK(progress_remaining(0, 80000) == 1.0);
  CHECK(progress_remaining(20000, 80000) == 0.75);
  CHECK(progress_remaining(40000, 80000) == 0.5);
  CHECK(progress_remaining(80000, 80000) == 0.0);
  CHECK(progress_remaining(81280, 80000) == 0.0);  // an overrun of the budget stops at 0, never below
  CHECK(scheduled(5e-4, RateSchedule::kLinear, 0.5) == 2.5e-4);  // at half the budget the learning rate is half
  CHECK(scheduled(0.2, RateSchedule::kLinear, 0.75) == Approx(0.15));
  CHECK(scheduled(0.2, RateSchedule::kLinear, 0.0) == 0.0);
  CHECK(scheduled(5e-4, RateSchedule::kConstant, 0.5) == 5e-4);  // constant: the value itself, bit for bit
  CHECK(scheduled(0.2, RateSchedule::kConstant, 0.0) == 0.2);
}

TEST_CASE("the update takes the scheduled learning rate and clip range", "[ppo][schedule]") {
  PpoConfig constant;
  const torch::Tensor full = updated(constant, 0.5);
  SECTION("linear learning rate at half the budget = constant half learning rate") {
    PpoConfig linear;
    linear.lr_schedule = "linear";
    PpoConfig half;
    half.learning_rate = 2.5e-4;
    const torch::Tensor a = updated(linear, 0.5);
    CHECK(torch::equal(a, updated(half, 0.5)));
    CHECK_FALSE(torch::equal(a, full));  // guard: the learning rate changes the update
    CHECK(torch::equal(updated(constant, 0.1), full));  // constant ignores the progress
    // At the end of the budget the rate is 0: the parameters do not move.
    ActorCritic start_net(4, NetworkShape::of(linear), false, 0.0, 3);
    const torch::Tensor start = params_view(start_net).clone();
    CHECK(torch::equal(updated(linear, 0.0), start));
  }
  SECTION("linear clip range at half the budget = constant half clip range") {
    PpoConfig linear;
    linear.clip_schedule = "linear";
    PpoConfig half;
    half.clip_range = 0.1;
    const torch::Tensor a = updated(linear, 0.5);
    CHECK(torch::equal(a, updated(half, 0.5)));
    CHECK_FALSE(torch::equal(a, full));  // guard: the clip range changes the update
  }
  SECTION("the same on the autograd backend") {
    PpoConfig linear;
    linear.backend = "torch";
    linear.lr_schedule = "linear";
    linear.clip_schedule = "linear";
    PpoConfig half;
    half.backend = "torch";
    half.learning_rate = 2.5e-4;
    half.clip_range = 0.1;
    CHECK(torch::equal(updated(linear, 0.5), updated(half, 0.5)));
  }
}

TEST_CASE("linear schedules and a non-default network: resumed equals uninterrupted, policy.pt fast-forwards",
          "[ppo][schedule][network][resume][train]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 8;
  c.eval.reeval_sets = 0;
  c.checkpoint_every = 1;
  c.keep_checkpoints = 10;
  c.ppo.n_steps = 512;
  c.ppo.lr_schedule = "linear";
  c.ppo.clip_schedule = "linear";
  c.ppo.activation = "relu";
  c.ppo.actor_layers = 3;
  c.ppo.critic_hidden = 32;
  c.max_steps = 6L * 512;
  const std::string straight = netopt_dir("straight"), resumed = netopt_dir("resumed");
  train(c, straight, false, {true});
  // The resumed run: the same run stopped after rollout 3 (its later checkpoints and final
  // files removed), then resumed with the same budget.
  train(c, resumed, false, {true});
  for (const auto& e : fs::directory_iterator(resumed + "/checkpoints")) {
    const std::string name = e.path().filename().string();
    const auto digits = name.find_first_of("0123456789");
    if (digits != std::string::npos && std::stol(name.substr(digits)) > 3L * 512) fs::remove(e.path());
  }
  fs::remove(resumed + "/policy.pt");
  fs::remove(resumed + "/summary.json");
  train(c, resumed, true, {true});
  const auto rows = rows_of(straight);
  REQUIRE(rows.size() == 7);  // header + 6 rollouts
  CHECK(rows_of(resumed) == rows);
  CHECK(test::read_text(resumed + "/policy.pt") == test::read_text(straight + "/policy.pt"));

  // Guard: the schedules reach the training (constant ones give other losses from the first update).
  TrainConfig constant = c;
  constant.ppo.lr_schedule = constant.ppo.clip_schedule = "constant";
  constant.max_steps = 512;
  const std::string plain = netopt_dir("constant");
  train(constant, plain, false, {true});
  const auto first = rows_of(plain);
  REQUIRE(first.size() == 2);
  CHECK(first[1][2] == rows[1][2]);  // the same first rollout (mean reward)
  CHECK(first[1][3] != rows[1][3]);  // another update (loss)

  // policy.pt records the network; its fast forward is taken (the probe agrees with the module).
  const ScriptPolicy p = load_script_policy(straight + "/policy.pt");
  CHECK(p.meta["network"]["activation"] == "relu");
  CHECK(p.meta["network"]["actor_layers"] == 3);
  CHECK(p.meta["network"]["critic_hidden"] == 32);
  std::string why;
  auto fast = extract_mlp(p, &why);
  INFO(why);
  REQUIRE(fast != nullptr);
  CHECK(fast->layers().size() == 4);
  CHECK(fast->activation() == Activation::kRelu);

  // The autograd backend trains the same network, same schedules, to nearly the same first update.
  TrainConfig torch_backend = c;
  torch_backend.ppo.backend = "torch";
  const std::string autograd = netopt_dir("autograd");
  train(torch_backend, autograd, false, {true});
  const auto t = rows_of(autograd);
  REQUIRE(t.size() == 7);
  CHECK(t[1][2] == rows[1][2]);
  CHECK(std::stod(t[1][5]) == Approx(std::stod(rows[1][5])).epsilon(1e-3));  // value loss
  CHECK(std::stod(t[1][6]) == Approx(std::stod(rows[1][6])).epsilon(1e-3));  // entropy
}

TEST_CASE("network and schedule options: config round trip, one-line errors", "[ppo][network][config]") {
  const std::string dir = netopt_dir("config", true);
  const std::string good = dir + "/good.toml";
  std::ofstream(good) << "[ppo]\nactor_layers = 3\nactor_hidden = 128\ncritic_layers = 1\nactivation = \"relu\"\n"
                         "lr_schedule = \"linear\"\nclip_schedule = \"linear\"\n";
  const TrainConfig c = TrainConfig::from_toml_file(good);
  CHECK(NetworkShape::of(c.ppo) == (NetworkShape{3, 128, 1, 64, Activation::kRelu}));
  CHECK(c.ppo.lr_schedule == "linear");
  CHECK(c.ppo.clip_schedule == "linear");
  std::ofstream(dir + "/resolved.toml") << c.to_toml();
  const TrainConfig r = TrainConfig::from_toml_file(dir + "/resolved.toml");
  CHECK(r.to_toml() == c.to_toml());
  CHECK(NetworkShape::of(r.ppo) == NetworkShape::of(c.ppo));
  const TrainConfig d = TrainConfig::defaults(1);
  CHECK(NetworkShape::of(d.ppo) == NetworkShape{});
  CHECK(d.ppo.lr_schedule == "constant");
  CHECK(d.ppo.clip_schedule == "constant");

  const std::pair<std::string, std::string> bad[] = {
      {"activation = \"sigmoid\"", "ppo.activation must be tanh or relu, got 'sigmoid'"},
      {"actor_layers = 0", "ppo.actor_layers must be in 1..8, got 0"},
      {"critic_layers = 9", "ppo.critic_layers must be in 1..8, got 9"},
      {"actor_hidden = -1", "ppo.actor_hidden must be in 0..4096 (0: hidden), got -1"},
      {"critic_hidden = 5000", "ppo.critic_hidden must be in 0..4096 (0: hidden), got 5000"},
      {"lr_schedule = \"cosine\"", "ppo.lr_schedule must be constant or linear, got 'cosine'"},
      {"clip_schedule = 1", "[ppo] clip_schedule must be a string"},
  };
  for (const auto& [line, message] : bad) {
    INFO(line);
    try {
      TrainConfig::from_toml_string("[ppo]\n" + line + "\n", "bad.toml");
      FAIL("accepted");
    } catch (const UserError& e) {
      const std::string what = e.what();
      CHECK_THAT(what, Catch::Contains(message));
      CHECK(what.find('\n') == std::string::npos);
    }
  }
  // And from the command line: one line on stderr, exit 2, nothing written.
  for (int i : {0, 1}) {
    const std::string path = dir + "/bad.toml";
    std::ofstream(path) << "[ppo]\n" << bad[i].first << "\n";
    const auto out = test::run_cli("train --quiet --config " + path + " --out " + dir + "/never");
    INFO(out.out);
    CHECK(out.code == 2);
    CHECK(test::count_lines(out.out) == 1);
    CHECK_THAT(out.out, Catch::Contains("nlinkrl: error: ") && Catch::Contains(bad[i].second));
    CHECK_FALSE(fs::exists(dir + "/never"));
  }
}

// Observation normalisation and reward scaling (SB3 VecNormalize semantics): the running
// statistics against hand-worked pooled values, the normaliser folded into policy.pt (module
// on raw states = the trainer's normalised forward), its statistics in the resume state
// (stopped and resumed = uninterrupted), frozen during evaluation; the evaluation trigger;
// presets as config layers.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include <fmt/format.h>
#include <toml++/toml.h>

#include "cli_run.hpp"
#include "nlinkrl/config/preset.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/rl/actor_controller.hpp"
#include "nlinkrl/rl/actor_export.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"
#include "nlinkrl/rl/reward_scaler.hpp"
#include "nlinkrl/rl/running_mean_std.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "progress_rows.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;

namespace {

std::string norm_dir(const std::string& name) { return test::fresh_dir("norm", name, false); }

// progress.csv's rows (no header) split into cells, without the two wall-clock columns.
std::vector<std::vector<std::string>> data_rows(const std::string& dir) {
  auto rows = test::progress_cells(dir);
  if (!rows.empty()) rows.erase(rows.begin());  // the header
  return rows;
}

// The rollouts whose row records an evaluation (eval_pass column, index 14, non-empty).
std::vector<int> evaluated_rollouts(const std::string& dir) {
  std::vector<int> out;
  for (const auto& r : data_rows(dir))
    if (!r.at(14).empty()) out.push_back(std::stoi(r.at(0)));
  return out;
}

Eigen::MatrixXd random_states(int rows, int dim, std::uint64_t seed, double offset, double scale) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd s(rows, dim);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < dim; ++c) s(r, c) = offset * (c + 1) + scale * (c + 1) * u(rng);
  return s;
}

}  // namespace

TEST_CASE("RunningMeanStd pools batches as SB3 does: prior count 1e-4, population variance", "[normalizer]") {
  // Pooled by hand: the prior is a pseudo-sample of weight 1e-4 with mean 0 and variance 1, so
  // for data x_i: mean = sum x / (n + 1e-4), var = (1e-4 + sum x^2 - (sum x)^2 / (n + 1e-4)) / (n + 1e-4).
  RunningMeanStd r(1);
  CHECK(r.mean()[0] == 0.0);
  CHECK(r.var()[0] == 1.0);
  CHECK(r.count() == 1e-4);
  const double a[] = {1.0, 3.0};
  r.update(a, 2);
  CHECK(r.mean()[0] == Approx(4.0 / 2.0001).epsilon(1e-13));
  CHECK(r.var()[0] == Approx((10.0001 - 16.0 / 2.0001) / 2.0001).epsilon(1e-13));  // ddof=1 would be ~2
  const double b[] = {5.0};
  r.update(b, 1);
  CHECK(r.count() == Approx(3.0001).epsilon(1e-15));
  CHECK(r.mean()[0] == Approx(9.0 / 3.0001).epsilon(1e-13));
  CHECK(r.var()[0] == Approx((35.0001 - 81.0 / 3.0001) / 3.0001).epsilon(1e-13));

  // The same data in other batches gives the same statistics (the parallel algorithm).
  RunningMeanStd one(1), three(1);
  const double all[] = {1.0, 3.0, 5.0};
  one.update(all, 3);
  for (double x : all) three.update(&x, 1);
  CHECK(one.mean()[0] == Approx(r.mean()[0]).epsilon(1e-14));
  CHECK(one.var()[0] == Approx(r.var()[0]).epsilon(1e-14));
  CHECK(three.var()[0] == Approx(r.var()[0]).epsilon(1e-13));

  // Samples are columns: component j of sample i at x[i * dim + j]; components are independent.
  RunningMeanStd two(2);
  const float cols[] = {1.0f, 10.0f, 3.0f, 30.0f};
  two.update(cols, 2);
  CHECK(two.mean()[0] == Approx(4.0 / 2.0001).epsilon(1e-13));
  CHECK(two.mean()[1] == Approx(40.0 / 2.0001).epsilon(1e-13));
  CHECK(two.var()[1] == Approx((1e-4 + 1000.0 - 1600.0 / 2.0001) / 2.0001).epsilon(1e-13));

  // The resume state round-trips exactly; a damaged one is a one-line error.
  const RunningMeanStd back = RunningMeanStd::from_json(nlohmann::json::parse(two.to_json().dump()), 2, "t");
  CHECK(back.mean() == two.mean());
  CHECK(back.var() == two.var());
  CHECK(back.count() == two.count());
  auto bad = two.to_json();
  bad["var"][1] = -1.0;
  CHECK_THROWS_WITH(RunningMeanStd::from_json(bad, 2, "t"), Catch::Contains("t: component 1"));
  CHECK_THROWS_WITH(RunningMeanStd::from_json(two.to_json(), 3, "t"), Catch::Contains("3 expected"));
}

TEST_CASE("RunningMeanStd: one sample at a time equals the batch formula bit for bit", "[normalizer]") {
  // update(x, 1) takes a shorter path (a rollout step of one copy); the reference is the
  // general formula, update_from_moments with the sample as the batch mean, variance
  // 0 + (x - (0 + x))^2 and count 1. Includes -0, a denormal float, a huge value and a non-finite one.
  const int dim = 5;
  RunningMeanStd fast(dim), general(dim);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double special[] = {-0.0, 0.0, 1e-40, -1e30, 1e-8};
  int compared = 0;
  for (int step = 0; step < 2000; ++step) {
    std::vector<float> x(dim);
    for (int j = 0; j < dim; ++j)
      x[j] = step % 97 == j ? static_cast<float>(special[j]) : static_cast<float>(std::ldexp(u(rng), j * 3 - 6));
    std::vector<double> m(dim), v(dim);
    for (int j = 0; j < dim; ++j) {
      m[j] = 0.0 + static_cast<double>(x[j]);
      const double e = static_cast<double>(x[j]) - m[j];
      v[j] = 0.0 + e * e;
    }
    fast.update(x.data(), 1);
    general.update_from_moments(m, v, 1.0);
    for (int j = 0; j < dim; ++j) {
      REQUIRE(std::signbit(fast.mean()[j]) == std::signbit(general.mean()[j]));
      REQUIRE(fast.mean()[j] == general.mean()[j]);
      REQUIRE(fast.var()[j] == general.var()[j]);
      ++compared;
    }
    REQUIRE(fast.count() == general.count());
  }
  CHECK(compared == 2000 * dim);
  CHECK(fast.mean()[0] != 0.0);  // guard: the statistics moved
  // A non-finite sample spoils both the same way (NaN from inf - inf).
  const float inf[] = {INFINITY, 0, 0, 0, 0};
  RunningMeanStd a = fast;
  a.update(inf, 1);
  std::vector<double> m = {INFINITY, 0, 0, 0, 0}, v = {std::nan(""), 0, 0, 0, 0};
  general.update_from_moments(m, v, 1.0);
  CHECK(std::isnan(a.var()[0]));
  CHECK(std::isnan(general.var()[0]));
  CHECK(a.mean()[0] == general.mean()[0]);
}

TEST_CASE("ObsNormalizer: clip((x - mean) / sqrt(var + 1e-8), +-10) with frozen statistics", "[normalizer]") {
  ObsNormalizer n(2);
  Eigen::MatrixXf batch(2, 2);
  batch << 1.0f, 3.0f,  // component 0: samples 1, 3
      0.5f, 0.5f;       // component 1: constant
  n.update(batch);
  const double m0 = 4.0 / 2.0001, v0 = (10.0001 - 16.0 / 2.0001) / 2.0001;
  const double m1 = 1.0 / 2.0001, v1 = (1e-4 + 0.5 - 1.0 / 2.0001) / 2.0001;  // about 5e-5
  Eigen::MatrixXf x(2, 3);
  x << 2.5f, 0.0f, 1.0f,
      0.5f, 0.6f, 0.4f;
  n.normalize(x);
  CHECK(x(0, 0) == Approx((2.5 - m0) / std::sqrt(v0 + 1e-8)).epsilon(1e-6));
  CHECK(x(1, 0) == Approx((0.5 - m1) / std::sqrt(v1 + 1e-8)).epsilon(1e-5));
  CHECK(x(0, 1) == Approx((0.0 - m0) / std::sqrt(v0 + 1e-8)).epsilon(1e-6));
  CHECK(x(1, 1) == 10.0f);   // (0.6 - 0.49998) / 0.0071 > 10: clipped
  CHECK(x(1, 2) == -10.0f);
  CHECK(n.rms().count() == Approx(2.0001).epsilon(1e-15));  // normalize() counted nothing
}

TEST_CASE("RewardScaler: ret = ret * gamma + r, r / sqrt(var + 1e-8) clipped, ret reset at episode end",
          "[normalizer]") {
  RewardScaler s(2, 0.5);
  const double r1[] = {1.0, 3.0};
  const std::uint8_t done1[] = {1, 0};
  double out[2];
  s.scale(r1, done1, out);
  // Returns (1, 3): the pooled variance of {1, 3} as above.
  const double v1 = (10.0001 - 16.0 / 2.0001) / 2.0001;
  CHECK(out[0] == Approx(1.0 / std::sqrt(v1 + 1e-8)).epsilon(1e-14));
  CHECK(out[1] == Approx(3.0 / std::sqrt(v1 + 1e-8)).epsilon(1e-14));
  CHECK(s.returns() == std::vector<double>{0.0, 3.0});  // copy 0's episode ended
  const double r2[] = {2.0, 2.0};
  const std::uint8_t done2[] = {0, 0};
  s.scale(r2, done2, out);
  // Returns (0 * 0.5 + 2, 3 * 0.5 + 2) = (2, 3.5); data {1, 3, 2, 3.5}.
  const double v2 = (1e-4 + 26.25 - 9.5 * 9.5 / 4.0001) / 4.0001;
  CHECK(s.returns() == std::vector<double>{2.0, 3.5});
  CHECK(s.ret_rms().var()[0] == Approx(v2).epsilon(1e-13));
  CHECK(out[0] == Approx(2.0 / std::sqrt(v2 + 1e-8)).epsilon(1e-14));

  // A single copy's first return has batch variance 0: the scaled reward hits the clip.
  RewardScaler one(1, 0.99);
  const double r[] = {1.0};
  const std::uint8_t d[] = {0};
  one.scale(r, d, out);
  CHECK(out[0] == 10.0);

  RewardScaler back(2, 0.5);
  back.from_json(nlohmann::json::parse(s.to_json().dump()));
  CHECK(back.returns() == s.returns());
  CHECK(back.ret_rms().var() == s.ret_rms().var());
  CHECK_THROWS_WITH(RewardScaler(3, 0.5).from_json(s.to_json()), Catch::Contains("3 finite returns expected"));
}

TEST_CASE("the exported policy folds the normaliser in: module on raw states = the trainer's normalised forward",
          "[normalizer][export]") {
  use_threads(1);
  const TrainConfig two = TrainConfig::defaults(2);
  const PendulumModel model(two.model, two.task);
  const int dim = model.state_dim();
  const double fmax = model.task().force_max;
  const std::string dir = test::fresh_dir("norm", "export", true);
  for (const bool discrete : {false, true}) {
    INFO("discrete " << discrete);
    ActorCritic policy(dim, 64, discrete, 0.0, 11);
    // Statistics far from (0, 1), different per component, so that normalising matters.
    ObsNormalizer norm(dim);
    const Eigen::MatrixXd seen = random_states(500, dim, 1, 0.3, 0.05);
    norm.update(seen.transpose().cast<float>());
    const Eigen::MatrixXd states = random_states(300, dim, 2, 0.3, 0.08);

    ActorController live(policy, fmax, &norm), raw(policy, fmax);
    Eigen::VectorXd f_live, f_raw, f_module, f_fast;
    live.forces(states, f_live);
    raw.forces(states, f_raw);
    REQUIRE((f_live - f_raw).cwiseAbs().maxCoeff() > 1e-3 * fmax);  // the normaliser changes the policy

    const std::string path = dir + (discrete ? "/d.pt" : "/c.pt");
    auto meta = policy_meta(model, "ppo", discrete ? "discrete" : "continuous");
    record_obs_normalization(meta);
    save_policy(path, actor_module(policy, fmax, &norm), meta);
    const ScriptPolicy loaded = load_script_policy(path);
    TorchScriptController module(loaded.module);
    module.forces(states, f_module);
    CHECK((f_module - f_live).cwiseAbs().maxCoeff() <= 1e-5 * fmax);
    // The fast forward takes the normaliser too and, in the trainer's order, its forces (up to
    // the head's float product with f_cart, which the live actor takes in double).
    std::string why;
    auto fast = extract_mlp(loaded, &why);
    INFO(why);
    REQUIRE(fast);
    REQUIRE(fast->input_norm());
    fast->forces(states, f_fast);
    CHECK((f_fast - f_live).cwiseAbs().maxCoeff() <= 1e-6 * fmax);
    CHECK(make_policy_controller(loaded, ForwardPath::kFast).description.find("normalised inputs") != std::string::npos);
  }
  // A module with the statistics but no record of the clip in meta.json falls back.
  ActorCritic policy(dim, 64, false, 0.0, 11);
  ObsNormalizer norm(dim);
  save_policy(dir + "/nometa.pt", actor_module(policy, fmax, &norm), policy_meta(model, "ppo", "continuous"));
  std::string why;
  CHECK(extract_mlp(load_script_policy(dir + "/nometa.pt"), &why) == nullptr);
  CHECK_THAT(why, Catch::Contains("obs_normalization.clip"));
}

TEST_CASE("normalised training: stopped and resumed equals uninterrupted, evaluation does not count observations",
          "[normalizer][resume][train]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 7;
  c.eval.reeval_sets = 0;
  c.checkpoint_every = 1;
  c.ppo.normalize_obs = true;
  c.ppo.normalize_reward = true;
  // Evaluate every second rollout whatever the reward: evaluations run, the clock must resume.
  c.eval.reward_threshold = -1.0;
  c.eval.trigger = "every";
  c.eval.trigger_every = 2;
  const int n = c.rollout_steps();
  const std::string a = norm_dir("resumed"), b = norm_dir("straight");
  c.max_steps = 3L * n;
  train(c, a, false, {true});
  c.max_steps = 6L * n;
  train(c, a, true, {true});
  train(c, b, false, {true});
  CHECK(data_rows(a) == data_rows(b));
  CHECK(test::read_text(a + "/policy.pt") == test::read_text(b + "/policy.pt"));
  CHECK(evaluated_rollouts(b) == std::vector<int>{1, 3, 5});

  // The statistics counted the first observation and every step's, nothing of the evaluations.
  const auto saved = CheckpointManager(b, 3).latest();
  REQUIRE(saved);
  double count = RunningMeanStd::kInitialCount;
  for (int i = 0; i < 1 + 6 * n; ++i) count = 1.0 + count;
  CHECK(saved->at("normalizer").at("obs_rms").at("count").get<double>() == count);
  CHECK(saved->at("normalizer").at("reward").at("ret_rms").at("count").get<double>() ==
        Approx(RunningMeanStd::kInitialCount + 6.0 * n));
  // And they are policy.pt's: its module carries exactly the checkpoint's means.
  const ScriptPolicy p = load_script_policy(b + "/policy.pt");
  const torch::Tensor mean = p.module.attr("obs_mean").toTensor();
  const auto want = saved->at("normalizer").at("obs_rms").at("mean").get<std::vector<double>>();
  REQUIRE(mean.numel() == static_cast<long>(want.size()));
  for (size_t i = 0; i < want.size(); ++i) CHECK(mean[i].item<double>() == want[i]);
}

TEST_CASE("a checkpoint without the normaliser the config asks for is not resumed", "[normalizer][resume][train]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(1);
  c.eval.reeval_sets = 0;
  c.checkpoint_every = 1;
  c.max_steps = c.rollout_steps();
  const std::string dir = norm_dir("mismatch");
  train(c, dir, false, {true});
  c.ppo.normalize_obs = true;
  c.max_steps *= 2;
  CHECK_THROWS_WITH(train(c, dir, true, {true}),
                    Catch::Contains("ppo.normalize_obs is true but the checkpoint has no observation statistics"));
}

TEST_CASE("reward scaling changes what PPO learns from, not the rollout reward lambda_r is checked on",
          "[normalizer][trigger][train]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 2;
  c.eval.reeval_sets = 0;
  c.max_steps = 2L * c.rollout_steps();
  const std::string plain = norm_dir("plain"), scaled = norm_dir("scaled");
  train(c, plain, false, {true});
  c.ppo.normalize_reward = true;
  train(c, scaled, false, {true});
  const auto rp = data_rows(plain), rs = data_rows(scaled);
  REQUIRE(rp.size() == 2);
  REQUIRE(rs.size() == 2);
  CHECK(rs[0][2] == rp[0][2]);  // the same first rollout, the environment's mean reward
  CHECK(rs[0][3] != rp[0][3]);  // a different loss: learned from other rewards
  CHECK(rs[1][2] != rp[1][2]);  // hence a different policy
}

TEST_CASE("evaluation triggers: the paper's gate and every k rollouts above lambda_r", "[trigger][train]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 1;
  c.eval.reeval_sets = 0;
  c.max_steps = 7L * c.rollout_steps();
  c.eval.reward_threshold = -1.0;  // every rollout is above it
  // Gate: needs a loss below lambda_l, so never before the first update.
  c.eval.loss_threshold = 1e9;
  std::string dir = norm_dir("gate-open");
  train(c, dir, false, {true});
  CHECK(evaluated_rollouts(dir) == std::vector<int>{2, 3, 4, 5, 6, 7});
  c.eval.loss_threshold = 1e-12;
  dir = norm_dir("gate-shut");
  train(c, dir, false, {true});
  CHECK(evaluated_rollouts(dir).empty());
  // Every 3 rollouts, no loss condition (lambda_l still 1e-12).
  c.eval.trigger = "every";
  c.eval.trigger_every = 3;
  dir = norm_dir("every3");
  train(c, dir, false, {true});
  CHECK(evaluated_rollouts(dir) == std::vector<int>{1, 4, 7});
  // Below lambda_r no trigger evaluates.
  c.eval.reward_threshold = 1.0;
  dir = norm_dir("every-below");
  train(c, dir, false, {true});
  CHECK(evaluated_rollouts(dir).empty());
  // trigger_every without "every" would be ignored: refused.
  c.eval.trigger = "gate";
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("eval.trigger_every = 3 applies only with eval.trigger = \"every\""));
  // A name outside the table cannot even be stored: the choice is an enum.
  CHECK_THROWS_WITH(c.eval.trigger = "sometimes", Catch::Contains("must be gate, every or last-step"));
}

TEST_CASE("config layers: preset, then config file, then flags, unknown presets are one line", "[config][preset]") {
  const std::string dir = test::fresh_dir("norm", "layers", true);
  std::filesystem::create_directories(dir + "/presets");
  std::ofstream(dir + "/presets/mine.toml") << "[ppo]\nlearning_rate = 0.001\ngamma = 0.98\nnormalize_obs = true\n"
                                               "[model]\nlinks = 2\n";
  std::ofstream(dir + "/file.toml") << "[ppo]\nlearning_rate = 0.002\n[run]\nseed = 9\n";
  const TrainConfig c = TrainConfig::from_toml_files({dir + "/presets/mine.toml", dir + "/file.toml"});
  CHECK(c.ppo.gamma == 0.98);           // the preset's
  CHECK(c.ppo.learning_rate == 0.002);  // the file's over the preset's
  CHECK(c.model.links == 2);            // from the preset, with 2-link task defaults
  CHECK(c.task.force_max == PendulumModel::default_task(2).force_max);
  CHECK(c.seed == 9);
  CHECK(TrainConfig::from_toml_files({dir + "/file.toml", dir + "/presets/mine.toml"}).ppo.learning_rate == 0.001);

  // The same through `train`: the flag over both, all resolved into config.toml.
  ::setenv("NLINKRL_PRESETS", (dir + "/presets").c_str(), 1);
  const std::string run = dir + "/run";
  auto r = test::run_cli("train --preset mine --config " + dir + "/file.toml --normalize-obs off --max-steps 1536 "
                         "--quiet --out " + run);
  INFO(r.out);
  CHECK(r.code == 0);
  const TrainConfig resolved = TrainConfig::from_toml_file(run + "/config.toml");
  CHECK(resolved.ppo.gamma == 0.98);
  CHECK(resolved.ppo.learning_rate == 0.002);
  CHECK(resolved.model.links == 2);
  CHECK(resolved.ppo.normalize_obs == false);
  r = test::run_cli("train --preset nope --quiet --out " + dir + "/nope 2>&1 >/dev/null", false);
  ::unsetenv("NLINKRL_PRESETS");
  CHECK(r.code == 2);
  CHECK(test::count_lines(r.out) == 1);
  CHECK_THAT(r.out, Catch::Contains("unknown preset 'nope'") && Catch::Contains("mine"));
  r = test::run_cli("train --preset ../presets/paper --quiet --out " + dir + "/path 2>&1 >/dev/null", false);
  CHECK(r.code == 2);
  CHECK_THAT(r.out, Catch::Contains("unknown preset '../presets/paper'"));
}

TEST_CASE("run.train_x_init widens the training resets, not the tests", "[config][train]") {
  const TrainConfig d = TrainConfig::defaults(1);
  CHECK(d.training_task().x_init == d.task.x_init);  // 0: one range for both, the paper's
  const TrainConfig w = TrainConfig::from_toml_string("[run]\ntrain_x_init = 0.3\n", "t", 1);
  CHECK(w.training_task().x_init == 0.3);
  CHECK(w.task.x_init == d.task.x_init);  // the evaluation protocol's range stays the task's
  CHECK(TrainConfig::from_toml_string(w.to_toml(), "back", 1).train_x_init == 0.3);
  CHECK_THROWS_WITH(TrainConfig::from_toml_string("[run]\ntrain_x_init = -0.1\n", "t", 1),
                    Catch::Contains("run.train_x_init must be in 0..10"));
  CHECK_THROWS_WITH(TrainConfig::from_toml_string("[run]\ntrain_x_init = nan\n", "t", 1),
                    Catch::Contains("train_x_init"));
  // Through the trainer: the task's own range given explicitly is the default run bit for bit;
  // a wider one changes the rollouts from the first on.
  const std::string dir = test::fresh_dir("norm", "train_x_init", true);
  const std::string common = " --links 1 --seed 2 --max-steps 2560 --quiet --out " + dir;
  REQUIRE(test::run_cli("train" + common + "/default").code == 0);
  REQUIRE(test::run_cli("train --train-x-init 0.05" + common + "/same").code == 0);
  REQUIRE(test::run_cli("train --train-x-init 0.6" + common + "/wide").code == 0);
  const auto base = data_rows(dir + "/default");
  REQUIRE(base.size() == 2);
  CHECK(data_rows(dir + "/same") == base);
  const auto wide = data_rows(dir + "/wide");
  REQUIRE(wide.size() == 2);
  CHECK(std::stod(wide[0].at(2)) < std::stod(base[0].at(2)));  // mean reward: farther starts, more falls
  CHECK(TrainConfig::from_toml_file(dir + "/wide/config.toml").train_x_init == 0.6);  // recorded in the run
}

TEST_CASE("presets: paper is the default bit for bit, robust selects its values by --links", "[config][preset][train]") {
  for (const int links : {1, 3}) {
    const TrainConfig p = config_from_layers(preset_layers("paper", links), links);
    CHECK(p.to_toml() == TrainConfig::defaults(links).to_toml());
  }
  // Each N gets its own values over the shared ones (anchors from presets/robust.toml).
  const TrainConfig two = config_from_layers(preset_layers("robust", 2), 2);
  const TrainConfig three = config_from_layers(preset_layers("robust", 3), 3);
  const TrainConfig four = config_from_layers(preset_layers("robust", 4), 4);
  for (const TrainConfig* c : {&two, &three, &four}) {
    CHECK(c->ppo.normalize_obs);
    CHECK(c->eval.trigger == EvalTrigger::kEvery);
    CHECK(c->eval.confirm_sets == 10);
  }
  CHECK(two.ppo.n_steps == 1024);
  CHECK(two.max_steps == 300000);
  CHECK(three.attempts == 4);
  CHECK(three.eval.confirm_x_init == 0.0625);
  CHECK(four.ppo.gamma == 0.995);
  CHECK(four.max_steps == 2000000);
  CHECK(two.to_toml() != three.to_toml());  // the tables differ: the selection can fail
  CHECK(three.to_toml() != four.to_toml());
  CHECK_THROWS_WITH(preset_layers("robust", 1), "preset 'robust' has values for 2, 3, 4 links, not for 1 (--links)");
  CHECK_THROWS_WITH(preset_layers("robust", 5), Catch::Contains("not for 5"));
  // The frozen settings of earlier rounds still load as config files.
  const std::string history = std::string(NLINKRL_SOURCE_DIR) + "/tools/experiments/robust/history/presets/";
  CHECK(TrainConfig::from_toml_files({history + "robust_round3.toml"}, 3).attempts == 3);

  // A sweep that names the preset runs, cell for cell, what `train --preset robust` runs.
  const std::string dir = test::fresh_dir("norm", "preset-sweep", true);
  std::ofstream(dir + "/spec.toml") << "[sweep]\npreset = \"robust\"\ncases = 1\nfirst_seed = 7\n"
                                       "[[axis]]\nkey = \"links\"\nvalues = [2, 4]\n";
  const SweepSpec spec = SweepSpec::from_file(dir + "/spec.toml");
  TrainConfig seeded = two;
  seeded.seed = 7;
  CHECK(spec.cell(0).config.to_toml() == seeded.to_toml());
  seeded = four;
  seeded.seed = 7;
  CHECK(spec.cell(1).config.to_toml() == seeded.to_toml());
  std::ofstream(dir + "/bad.toml") << "[sweep]\npreset = \"nosuch\"\ncases = 1\n";
  CHECK_THROWS_WITH(SweepSpec::from_file(dir + "/bad.toml"), Catch::Contains("unknown preset 'nosuch'"));
}

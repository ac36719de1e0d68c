// eval.trigger on constructed rollouts: which reward each rule reads, the loss condition only
// under the paper's gate, and the spacing rules of "every" and "last-step".
#include <fstream>
#include <sstream>
#include <vector>

#include <catch2/catch.hpp>

#include "nlinkrl/config/settings.hpp"
#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/rl/rollout_buffer.hpp"
#include "nlinkrl/train/evaluation_trigger.hpp"
#include "nlinkrl/util/error.hpp"

using namespace nlinkrl;

namespace {

// A rollout of 4 steps x 2 copies whose environment rewards are given step by step.
RolloutBuffer rollout(const std::vector<std::vector<double>>& rewards) {
  RolloutBuffer b(static_cast<int>(rewards.size()), 2, 1, 1);
  const unsigned char starts[2] = {0, 0};
  const float values[2] = {0, 0}, log_probs[2] = {0, 0};
  for (const auto& step : rewards) b.add(step.data(), starts, values, log_probs);
  return b;
}

TriggerInput after(const RolloutBuffer& b, int rollouts) {
  TriggerInput in;
  in.mean_reward = b.mean_reward();
  in.last_step_reward = b.last_step_reward();
  in.has_loss = true;
  in.last_loss = 1.0;  // far above lambda_l: the paper's gate would never fire
  in.rollouts = rollouts;
  in.timesteps = static_cast<long>(rollouts) * b.size();
  return in;
}

EvalConfig with_trigger(const std::string& trigger) {
  EvalConfig e;
  e.trigger = trigger;
  return e;
}

}  // namespace

TEST_CASE("last-step fires on the last transition's reward, not the rollout's mean", "[train][trigger]") {
  // Poor rollout, good last step: mean (0.1+0.2+0.1+0.3+0.2+0.2+0.95+0.97)/8 = 0.3775 < 0.9,
  // last step (0.95 + 0.97) / 2 = 0.96 > 0.9.
  const RolloutBuffer rising = rollout({{0.1, 0.2}, {0.1, 0.3}, {0.2, 0.2}, {0.95, 0.97}});
  CHECK(rising.mean_reward() == Approx(0.3775));
  CHECK(rising.last_step_reward() == Approx(0.96));
  CHECK(should_evaluate(with_trigger("last-step"), after(rising, 1)));
  CHECK_FALSE(should_evaluate(with_trigger("every"), after(rising, 1)));
  CHECK_FALSE(should_evaluate(with_trigger("gate"), after(rising, 1)));

  // Good rollout, poor last step: mean (6 x 1.0 + 0.85 + 0.9) / 8 = 0.96875 > 0.9, last step
  // (0.85 + 0.9) / 2 = 0.875 < 0.9.
  const RolloutBuffer falling = rollout({{1.0, 1.0}, {1.0, 1.0}, {1.0, 1.0}, {0.85, 0.9}});
  CHECK(falling.mean_reward() == Approx(0.96875));
  CHECK(falling.last_step_reward() == Approx(0.875));
  CHECK_FALSE(should_evaluate(with_trigger("last-step"), after(falling, 1)));
  CHECK(should_evaluate(with_trigger("every"), after(falling, 1)));
  // The paper's gate also needs the loss below lambda_l.
  TriggerInput low_loss = after(falling, 1);
  CHECK_FALSE(should_evaluate(with_trigger("gate"), low_loss));
  low_loss.last_loss = 0.005;
  CHECK(should_evaluate(with_trigger("gate"), low_loss));
  low_loss.has_loss = false;  // before the first update there is no loss to read
  CHECK_FALSE(should_evaluate(with_trigger("gate"), low_loss));

  // The threshold is strict, as the paper's "exceeds".
  const RolloutBuffer at = rollout({{0.0, 0.0}, {0.9, 0.9}});
  CHECK(at.last_step_reward() == 0.9);
  CHECK_FALSE(should_evaluate(with_trigger("last-step"), after(at, 1)));
}

TEST_CASE("last-step waits min_steps_between training steps after an evaluation", "[train][trigger]") {
  const RolloutBuffer good = rollout({{0.5, 0.5}, {0.95, 0.95}});  // 4 timesteps a rollout
  EvalConfig e = with_trigger("last-step");
  e.min_steps_between = 10;
  TriggerInput in = after(good, 5);  // 20 timesteps
  in.last_eval_rollout = 3;          // at 12: 8 steps ago
  in.last_eval_timesteps = 12;
  CHECK_FALSE(should_evaluate(e, in));
  in.rollouts = 6;
  in.timesteps = 24;                 // 12 steps after it
  CHECK(should_evaluate(e, in));
  in.last_eval_timesteps = 14;       // exactly 10 after it
  CHECK(should_evaluate(e, in));
  e.min_steps_between = 0;           // every rollout
  in.last_eval_timesteps = 24;
  CHECK(should_evaluate(e, in));
}

TEST_CASE("eval.trigger last-step and min_steps_between in a config file", "[train][trigger][config]") {
  const TrainConfig c = TrainConfig::from_toml_string(
      "[eval]\ntrigger = \"last-step\"\nmin_steps_between = 2560\nafter_update = true\n", "t.toml");
  CHECK(c.eval.trigger == "last-step");
  CHECK(c.eval.min_steps_between == 2560);
  CHECK(c.eval.after_update);
  const TrainConfig back = TrainConfig::from_toml_string(c.to_toml(), "back.toml");
  CHECK(back.eval.min_steps_between == 2560);
  CHECK(back.eval.after_update);
  // min_steps_between belongs to last-step: with another trigger it is a mistake, not ignored.
  CHECK_THROWS_AS(TrainConfig::from_toml_string("[eval]\nmin_steps_between = 5\n", "t.toml"), UserError);
  CHECK_THROWS_AS(TrainConfig::from_toml_string("[eval]\ntrigger = \"last-step\"\nmin_steps_between = -1\n", "t.toml"),
                  UserError);
  CHECK_THROWS_AS(TrainConfig::from_toml_string("[eval]\ntrigger = \"laststep\"\n", "t.toml"), UserError);
}

TEST_CASE("docs/options.md is the settings table as `nlinkrl options` prints it", "[config][docs]") {
  std::ifstream in(std::string(NLINKRL_SOURCE_DIR) + "/docs/options.md");
  std::stringstream file;
  file << in.rdbuf();
  INFO("regenerate it: build/nlinkrl options > docs/options.md");
  CHECK(file.str() == settings_reference_markdown());
  CHECK(file.str().find("| `eval.trigger` | `gate` |") != std::string::npos);  // guard: a real table
}

// Adaptive curriculum: the level rule, its end, its resume state; and the rollout score.
#include <cmath>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/curriculum/rollout_score.hpp"
#include "nlinkrl/util/error.hpp"

using namespace nlinkrl;
using Catch::Contains;

TEST_CASE("adaptive level falls on good rollouts, holds or recovers on poor ones", "[curriculum]") {
  AdaptiveCurriculum a({1.0, 8.0});  // defaults: threshold 0.8, lower 0.5, step 0.25, restore 0.05
  CHECK(a.level(0) == 1.0);
  CHECK(a.coefficients(0).stiffness == std::vector<double>{1.0, 8.0});
  a.update(0.95);
  CHECK(a.level(0) == 0.75);
  a.update(0.8);  // the threshold itself counts as good
  CHECK(a.level(0) == 0.5625);
  CHECK(a.coefficients(123).stiffness == std::vector<double>{0.5625, 4.5});
  CHECK(a.coefficients(123).damping == std::vector<double>{0.1 * 0.5625, 0.1 * 4.5});
  a.update(0.6);  // between the thresholds: hold
  CHECK(a.level(0) == 0.5625);
  a.update(std::nan(""));  // a broken rollout changes nothing
  CHECK(a.level(0) == 0.5625);
  a.update(0.3);  // poor: give some help back
  CHECK(a.level(0) == 0.5625 + 0.05);
  CHECK(a.state().rollouts == 5);
  for (int i = 0; i < 20; ++i) a.update(0.0);
  CHECK(a.level(0) == 1.0);  // capped at the initial help
  CHECK_FALSE(a.finished(0));
}

TEST_CASE("adaptive level reaches exactly zero and stays there", "[curriculum]") {
  AdaptiveCurriculum a({1.0, 4.0, 1.0});
  // 0.75^13 = 0.0238 >= floor 0.02, 0.75^14 = 0.0178 < floor: the 14th good rollout ends it.
  for (int i = 0; i < 13; ++i) a.update(1.0);
  CHECK(a.level(0) == Approx(std::pow(0.75, 13)));
  CHECK_FALSE(a.finished(0));
  a.update(1.0);
  CHECK(a.level(0) == 0.0);
  CHECK(a.finished(0));
  for (int i = 0; i < 10; ++i) a.update(-5.0);  // even very poor rollouts do not restart it
  CHECK(a.level(0) == 0.0);
  CHECK(a.finished(1000000));
  const SpringDampers sd = a.coefficients(0);
  CHECK(sd.stiffness == std::vector<double>{0, 0, 0});
  CHECK(sd.damping == std::vector<double>{0, 0, 0});
  CHECK(sd.all_zero());
  CHECK(AdaptiveCurriculum({0.0, 0.0}).finished(0));  // nothing to withdraw
}

TEST_CASE("adaptive state round-trips through to_json / from_json", "[curriculum]") {
  AdaptiveParams p;
  p.threshold = 0.9;
  p.lower_threshold = 0.4;
  p.step = 0.3;
  p.restore = 0.1;
  p.floor = 0.05;
  AdaptiveCurriculum a({1.0, 0.3, 0.7}, p, 0.2);
  for (double r : {0.95, 0.95, 0.1, 0.95, 0.5}) a.update(r);
  const double level = a.level(0);
  REQUIRE(level > 0.0);
  REQUIRE(level < 1.0);

  const nlohmann::json j = nlohmann::json::parse(a.to_json().dump());  // through a file's text
  AdaptiveCurriculum b({1.0, 0.3, 0.7}, p, 0.2);
  b.from_json(j);
  CHECK(b.state().level == level);
  CHECK(b.state().rollouts == 5);
  CHECK(b.coefficients(0).stiffness == a.coefficients(0).stiffness);
  CHECK(b.coefficients(0).damping == a.coefficients(0).damping);
  // Both continue identically.
  a.update(0.95);
  b.update(0.95);
  CHECK(b.state().level == a.state().level);

  std::unique_ptr<CurriculumPolicy> c = make_curriculum(j);
  CHECK(c->level(0) == level);
  CHECK(c->describe() == AdaptiveCurriculum::from_json_config(j).describe());

  AdaptiveCurriculum other({1.0, 0.3, 0.7});  // default parameters
  CHECK_THROWS_WITH(other.from_json(j), Contains("differs"));
  nlohmann::json bad = j;
  bad["state"]["level"] = 1.5;
  CHECK_THROWS_WITH(b.from_json(bad), Contains("1.5"));
  bad = j;
  bad.erase("state");
  CHECK_THROWS_AS(b.from_json(bad), UserError);

  AdaptiveCurriculum direct({1.0, 0.3, 0.7}, p, 0.2);
  direct.restore(a.state());
  CHECK(direct.state().level == a.state().level);
  CHECK_THROWS_AS(direct.restore({0.01, 0}), UserError);  // below the floor but not 0
}

TEST_CASE("adaptive parameters are validated", "[curriculum]") {
  auto with = [](auto change) {
    AdaptiveParams p;
    change(p);
    return AdaptiveCurriculum({1.0, 1.0}, p);
  };
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.step = 0; }), Contains("step"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.step = 1; }), Contains("step"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.lower_threshold = 0.9; }),
                    Contains("lower threshold"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.floor = 1; }), Contains("floor"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.restore = -0.1; }), Contains("restore"));
  CHECK_THROWS_WITH(AdaptiveCurriculum({1.0, -1.0}), Contains("-1"));
  CHECK_THROWS_WITH(AdaptiveCurriculum({1.0, 1.0}, {}, 0.1, 2), Contains("needs 3 values"));
  CHECK_THROWS_WITH(AdaptiveCurriculum({1.0, 1.0}, {}, -0.1), Contains("zeta"));
}

TEST_CASE("rollout score counts steps lost to early termination as zero reward", "[curriculum]") {
  RolloutScore s;
  CHECK(s.value() == 0.0);
  s.add(1.0, false, 1, 10);
  s.add(1.0, false, 2, 10);
  s.add(1.0, true, 3, 10);  // terminated after 3 of 10 steps: 7 steps lost
  CHECK(s.value() == 3.0 / 10.0);
  CHECK(s.steps() == 3);
  s.clear();
  s.add(0.5, false, 10, 10);  // truncated at full length: nothing lost
  CHECK(s.value() == 0.5);

  // On the pendulum: a falling uncontrolled link scores near 0, a spring-held one near 1
  // (the cart spring stops the drift from the random initial cart velocity).
  ModelOptions o;
  PendulumModel model(o);
  auto score = [&](double k0, double k1) {
    PendulumBatch batch(model, 2, 5);
    batch.set_spring_dampers({{k0, k1}, {0.1 * k0, 0.1 * k1}});
    batch.reset_all();
    RolloutScore r;
    const double zero[2] = {0, 0};
    for (int i = 0; i < model.task().max_episode_steps; ++i) {
      batch.step(zero);
      r.add(batch);
      batch.reset_done();
    }
    return r.value();
  };
  CHECK(score(0.0, 0.0) < 0.1);
  CHECK(score(1.0, 2.0) > 0.9);
}

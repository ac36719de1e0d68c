// Adaptive curriculum: the level rule, its end, its resume state; and the rollout score.
#include <cmath>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/curriculum/rollout_score.hpp"
#include "nlinkrl/util/error.hpp"

using namespace nlinkrl;
using Catch::Contains;

TEST_CASE("adaptive level: withdrawal pace follows the score, never stops, never rises",
          "[curriculum]") {
  AdaptiveCurriculum a({1.0, 8.0});  // defaults: min_step 0.5, max_step 0.8, floor 0.05
  CHECK(a.level(0) == 1.0);
  CHECK(a.coefficients(0).stiffness == std::vector<double>{1.0, 8.0});
  a.update(0.0);  // a failed rollout still withdraws min_step
  CHECK(a.level(0) == Approx(0.5));
  a.update(0.5);  // linear in between: w = 0.65
  CHECK(a.level(0) == Approx(0.5 * 0.35));
  const double l = a.level(0);
  CHECK(a.coefficients(123).stiffness == std::vector<double>{l * 1.0, l * 8.0});
  CHECK(a.coefficients(123).damping == std::vector<double>{0.1 * (l * 1.0), 0.1 * (l * 8.0)});
  a.update(1.0);  // a perfect one withdraws max_step: 0.035 is below the floor, so exactly 0
  CHECK(a.level(0) == 0.0);
  AdaptiveCurriculum b({1.0, 8.0});
  b.update(1.0);
  CHECK(b.level(0) == Approx(0.2));
  AdaptiveCurriculum c({1.0, 8.0});
  c.update(std::nan(""));  // a broken rollout counts as score 0, not as a reason to hold
  CHECK(c.level(0) == Approx(0.5));
  c.update(-3.0);  // scores are clamped to [0, 1]
  CHECK(c.level(0) == Approx(0.25));
  CHECK(c.state().rollouts == 2);
  AdaptiveCurriculum d({1.0, 8.0});
  d.update(7.0);
  CHECK(d.level(0) == Approx(0.2));
}

TEST_CASE("adaptive level reaches exactly zero within max_rollouts whatever the scores",
          "[curriculum]") {
  const AdaptiveParams p;
  // 0.5^4 = 0.0625 >= floor 0.05, 0.5^5 = 0.03125 < floor: at most 5 rollouts.
  CHECK(p.max_rollouts() == 5);
  const std::vector<std::vector<double>> sequences = {
      std::vector<double>(20, 0.0),                           // never copes
      std::vector<double>(20, 1.0),                           // always copes
      {0.1, 0.9, 0.0, 0.95, 0.2, std::nan(""), 0.4, 1.0, 0.0, 0.3, 0.3, 0.3},
      {0.97, 0.97, 0.97, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1}};
  for (const auto& scores : sequences) {
    AdaptiveCurriculum a({1.0, 4.0, 1.0});
    double before = a.level(0);
    int n = 0;
    for (double s : scores) {
      a.update(s);
      CHECK(a.level(0) <= before);  // never above the previous level, hence never above 1
      CHECK((a.level(0) == 0.0 || a.level(0) >= p.floor));
      before = a.level(0);
      if (!a.finished(0)) ++n;
    }
    CHECK(a.finished(0));
    CHECK(n < p.max_rollouts());  // the max_rollouts()-th update at the latest ends it
    CHECK(a.coefficients(0).all_zero());
  }
  AdaptiveCurriculum slow({1.0, 4.0, 1.0});
  for (int i = 0; i < 4; ++i) slow.update(0.0);
  CHECK(slow.level(0) == Approx(std::pow(0.5, 4)));
  CHECK_FALSE(slow.finished(0));
  slow.update(0.0);
  CHECK(slow.level(0) == 0.0);  // exactly, not 0.5^5
  AdaptiveCurriculum fast({1.0, 4.0, 1.0});
  fast.update(1.0);
  CHECK(fast.level(0) == Approx(0.2));
  fast.update(1.0);  // 0.04 < floor
  CHECK(fast.level(0) == 0.0);
  for (int i = 0; i < 10; ++i) fast.update(1.0);  // once off, it stays off
  CHECK(fast.level(0) == 0.0);
  CHECK(fast.finished(1000000));
  const SpringDampers sd = fast.coefficients(0);
  CHECK(sd.stiffness == std::vector<double>{0, 0, 0});
  CHECK(sd.damping == std::vector<double>{0, 0, 0});
  CHECK(sd.all_zero());
  CHECK(AdaptiveCurriculum({0.0, 0.0}).finished(0));  // nothing to withdraw
}

TEST_CASE("adaptive state round-trips through to_json / from_json", "[curriculum]") {
  AdaptiveParams p;
  p.min_step = 0.1;
  p.max_step = 0.4;
  p.floor = 0.01;
  AdaptiveCurriculum a({1.0, 0.3, 0.7}, p, 0.2);
  for (double r : {0.95, 0.95, 0.1, 0.95, 0.5}) a.update(r);
  const double level = a.level(0);
  REQUIRE(level > 0.0);
  REQUIRE(level < 1.0);

  const nlohmann::json j = nlohmann::json::parse(a.to_json().dump());  // through a file's text
  CHECK(j.at("min_step") == 0.1);
  AdaptiveCurriculum b({1.0, 0.3, 0.7}, p, 0.2);
  b.from_json(j);
  CHECK(b.state().level == level);
  CHECK(b.state().rollouts == 5);
  CHECK(b.coefficients(0).stiffness == a.coefficients(0).stiffness);
  CHECK(b.coefficients(0).damping == a.coefficients(0).damping);
  // Both continue identically, to the same rollout at which they end.
  for (int i = 0; i < 60; ++i) {
    a.update(0.3);
    b.update(0.3);
    REQUIRE(b.state().level == a.state().level);
  }
  CHECK(a.finished(0));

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
  bad = j;
  bad.erase("max_step");  // e.g. a resume state written by the old threshold rule
  CHECK_THROWS_WITH(b.from_json(bad), Contains("malformed"));
  bad = j;
  bad["state"]["rollouts"] = 1e300;  // converting it to long would be undefined
  CHECK_THROWS_WITH(b.from_json(bad), Contains("curriculum state rollouts = 1e+300 is not a whole number"));

  AdaptiveCurriculum direct({1.0, 0.3, 0.7}, p, 0.2);
  direct.restore(b.state());
  CHECK(direct.state().level == b.state().level);
  CHECK_THROWS_AS(direct.restore({0.005, 0}), UserError);  // below the floor but not 0
}

TEST_CASE("adaptive parameters are validated", "[curriculum]") {
  auto with = [](auto change) {
    AdaptiveParams p;
    change(p);
    return AdaptiveCurriculum({1.0, 1.0}, p);
  };
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.min_step = 0; }), Contains("min_step"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.min_step = 0.9; }), Contains("max_step"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.max_step = 1; }), Contains("max_step"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.floor = 0; }), Contains("floor"));
  CHECK_THROWS_WITH(with([](AdaptiveParams& p) { p.floor = 1; }), Contains("floor"));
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

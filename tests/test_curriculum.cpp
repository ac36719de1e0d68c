// Curriculum: decay functions, schedules (parsing, validation, stage values) and the fixed
// Curriculum's coefficients, level and resume state.
#include <cmath>
#include <memory>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/curriculum/schedule.hpp"
#include "nlinkrl/util/error.hpp"

using namespace nlinkrl;
using Catch::Contains;

namespace {
constexpr DecayFunction kAll[] = {DecayFunction::linear, DecayFunction::exponential,
                                  DecayFunction::quadratic, DecayFunction::sqrt,
                                  DecayFunction::discrete};
}  // namespace

TEST_CASE("decay functions match their formulas at tau = 0, 1/4, 1/2, 3/4, 1", "[curriculum]") {
  const double f = 0.005;
  struct Row {
    DecayFunction fn;
    double at[5];  // tau = 0, 0.25, 0.5, 0.75, 1
  };
  const Row rows[] = {
      {DecayFunction::linear, {1, 1 - 0.25, 1 - 0.5, 1 - 0.75, 0}},
      {DecayFunction::quadratic, {1, 1 - 0.25 * 0.25, 1 - 0.5 * 0.5, 1 - 0.75 * 0.75, 0}},
      {DecayFunction::sqrt, {1, 1 - std::sqrt(0.25), 1 - std::sqrt(0.5), 1 - std::sqrt(0.75), 0}},
      {DecayFunction::exponential,
       {1, std::sqrt(std::sqrt(f)), std::sqrt(f), std::sqrt(f) * std::sqrt(std::sqrt(f)), 0}},
      {DecayFunction::discrete, {1, 1, 1, 1, 0}},
  };
  const double taus[5] = {0, 0.25, 0.5, 0.75, 1};
  for (const Row& r : rows) {
    for (int i = 0; i < 5; ++i) {
      INFO(to_string(r.fn) << " at tau = " << taus[i]);
      CHECK(decay_value(r.fn, taus[i], f) == Approx(r.at[i]).epsilon(1e-14));
    }
    // The ends are exact, not approximately right: the assistance really starts and stops.
    CHECK(decay_value(r.fn, 0.0, f) == 1.0);
    CHECK(decay_value(r.fn, 1.0, f) == 0.0);
    CHECK(decay_value(r.fn, 2.5, f) == 0.0);
    CHECK(decay_value(r.fn, -0.5, f) == 1.0);
    CHECK(decay_value(r.fn, std::nan(""), f) == 0.0);
  }
  // The exponential's rest f^tau -> f drops to the next value only at tau = 1.
  CHECK(decay_value(DecayFunction::exponential, 0.999999, f) == Approx(f).epsilon(1e-4));
  CHECK(decay_value(DecayFunction::exponential, 0.5, 0.5) == Approx(std::sqrt(0.5)));
}

TEST_CASE("decay function names round-trip and anything else is rejected", "[curriculum]") {
  for (DecayFunction fn : kAll) CHECK(parse_decay_function(to_string(fn)) == fn);
  CHECK(std::string(to_string(DecayFunction::sqrt)) == "sqrt");
  CHECK_THROWS_AS(parse_decay_function("Linear"), UserError);
  CHECK_THROWS_WITH(parse_decay_function("square_root"), Contains("'square_root'"));
  CHECK_THROWS_WITH(parse_decay_function(""), Contains("linear, exponential"));
  CHECK_THROWS_WITH(check_decay_factor(0.0), Contains("decay factor"));
  CHECK_THROWS_WITH(check_decay_factor(1.5), Contains("1.5"));
  CHECK_NOTHROW(check_decay_factor(1.0));
}

TEST_CASE("single-stage curriculum: c0 at the start, zero at the decay step", "[curriculum]") {
  const long T = 7000;
  const std::vector<double> c0 = {1.0, 0.8};
  for (DecayFunction fn : kAll) {
    INFO(to_string(fn));
    const Curriculum cl(Schedule::from_values("1,0.8", T), fn, 0.005, 0.1);
    CHECK(cl.links() == 1);
    const SpringDampers start = cl.coefficients(0);
    CHECK(start.stiffness == c0);
    CHECK(start.damping == std::vector<double>{0.1 * 1.0, 0.1 * 0.8});
    CHECK(cl.level(0) == 1.0);
    for (long t : {T / 4, T / 2, 3 * T / 4}) {
      const double g = decay_value(fn, static_cast<double>(t) / T, 0.005);
      const SpringDampers sd = cl.coefficients(t);
      CHECK(sd.stiffness[0] == Approx(g * 1.0));
      CHECK(sd.stiffness[1] == Approx(g * 0.8));
      CHECK(sd.damping[1] == Approx(0.1 * g * 0.8));
      CHECK(cl.level(t) == Approx(g));
      CHECK_FALSE(cl.finished(t));
    }
    CHECK_FALSE(cl.finished(T - 1));
    CHECK(cl.coefficients(T - 1).stiffness[1] > 0.0);
    for (long t : {T, T + 1, 10 * T}) {
      const SpringDampers end = cl.coefficients(t);
      CHECK(end.stiffness == std::vector<double>{0.0, 0.0});
      CHECK(end.damping == std::vector<double>{0.0, 0.0});
      CHECK(cl.finished(t));
      CHECK(cl.level(t) == 0.0);
    }
    CHECK(cl.coefficients(-100).stiffness == c0);  // before training: the initial values
  }
  // The paper's choice at half time: exponential with f = 0.005 leaves sqrt(0.005) of c0.
  const Curriculum ex(Schedule::from_values("1,0.8", T));
  CHECK(ex.coefficients(T / 2).stiffness[1] == Approx(0.8 * std::sqrt(0.005)));
}

TEST_CASE("multi-stage schedule reaches each next stage's values at its decay step", "[curriculum]") {
  const Schedule s = Schedule::parse("1,8@5000;0.5,4@9000", 1);
  REQUIRE(s.stages().size() == 2);
  CHECK(s.stages()[0].values == std::vector<double>{1, 8});
  CHECK(s.stages()[0].decay_step == 5000);
  CHECK(s.end_step() == 9000);
  CHECK(s.stage_at(0) == 0);
  CHECK(s.stage_at(4999) == 0);
  CHECK(s.stage_at(5000) == 1);
  CHECK(s.stage_at(9000) == 2);

  const Curriculum lin(s, DecayFunction::linear);
  CHECK(lin.coefficients(0).stiffness == std::vector<double>{1, 8});
  CHECK(lin.coefficients(2500).stiffness[0] == Approx(0.75));
  CHECK(lin.coefficients(2500).stiffness[1] == Approx(6.0));
  CHECK(lin.coefficients(5000).stiffness == std::vector<double>{0.5, 4});  // exact
  CHECK(lin.coefficients(7000).stiffness[1] == Approx(2.0));
  CHECK(lin.coefficients(9000).stiffness == std::vector<double>{0, 0});
  CHECK(lin.level(5000) == 0.5);  // max c(t) = 4 of max c = 8
  CHECK_FALSE(lin.finished(8999));
  CHECK(lin.finished(9000));

  const Curriculum dis(s, DecayFunction::discrete);
  CHECK(dis.coefficients(4999).stiffness == std::vector<double>{1, 8});
  CHECK(dis.coefficients(5000).stiffness == std::vector<double>{0.5, 4});
  CHECK(dis.coefficients(8999).stiffness == std::vector<double>{0.5, 4});
  CHECK(dis.coefficients(9000).stiffness == std::vector<double>{0, 0});

  const Curriculum ex(s, DecayFunction::exponential, 0.005);
  const double g = std::pow(0.005, 4999.0 / 5000.0);
  CHECK(ex.coefficients(4999).stiffness[1] == Approx(4 + (8 - 4) * g));
  CHECK(ex.coefficients(5000).stiffness == std::vector<double>{0.5, 4});
  CHECK(ex.coefficients(7000).stiffness[1] == Approx(4 * std::sqrt(0.005)));
}

TEST_CASE("schedule text round-trips exactly", "[curriculum]") {
  const Schedule s = Schedule::parse(" 1, 0.1 ,3e-3 @ 5000 ; 0.7,0.35,1e-9@12000", 2);
  CHECK(s.links() == 2);
  CHECK(s.to_string() == "1,0.1,0.003@5000;0.7,0.35,1e-09@12000");
  CHECK(Schedule::parse(s.to_string(), 2) == s);
  CHECK(Schedule::from_values("1,0.8", 7000).to_string() == "1,0.8@7000");
  CHECK(Schedule::parse("1,0.8@7e3", 1).end_step() == 7000);
}

TEST_CASE("schedule validation names the problem", "[curriculum]") {
  CHECK_THROWS_AS(Schedule::parse("1,8@5000;0.5,4@5000", 1), UserError);
  CHECK_THROWS_WITH(Schedule::parse("1,8@5000;0.5,4@5000", 1), Contains("must increase"));
  CHECK_THROWS_WITH(Schedule::parse("1,8@5000;0.5,4@4000", 1),
                    Contains("stage 2 ends at 4000"));
  CHECK_THROWS_WITH(Schedule::parse("1,8,3@5000", 1), Contains("needs 2 values"));
  CHECK_THROWS_WITH(Schedule::parse("1,8@5000;0.5@9000", 1), Contains("stage 2"));
  CHECK_THROWS_WITH(Schedule::parse("1,-8@5000", 1), Contains("-8"));
  CHECK_THROWS_WITH(Schedule::parse("1,-8@5000", 1), Contains("must be in 0..1e6"));
  CHECK_THROWS_WITH(Schedule::parse("1,8@0", 1), Contains("decay step must be > 0"));
  CHECK_THROWS_WITH(Schedule::parse("1,8@-10", 1), Contains("-10"));
  CHECK_THROWS_WITH(Schedule::parse("", 1), Contains("empty"));
  CHECK_THROWS_WITH(Schedule::parse("1,8@5000;", 1), Contains("stage 2"));
  CHECK_THROWS_WITH(Schedule::parse("1,x@5000", 1), Contains("'x'"));
  CHECK_THROWS_WITH(Schedule::parse("1,8", 1), Contains("VALUES@DECAY_STEP"));
  CHECK_THROWS_WITH(Schedule::parse("1,8@50.5", 1), Contains("whole number"));
  CHECK_THROWS_WITH(Schedule::parse("1,inf@5000", 1), Contains("not a finite number"));
  CHECK_THROWS_WITH(Schedule::from_values("1,0.8", 0), Contains("> 0"));
  CHECK_THROWS_WITH(Schedule::from_values("1,0.8", 7000, 2), Contains("needs 3 values"));
  CHECK_THROWS_WITH(Schedule::from_values(std::vector<double>{1}, 7000), Contains("at least 1 joint"));
  CHECK_THROWS_WITH(Schedule(std::vector<ScheduleStage>{}), Contains("empty"));
  CHECK_THROWS_WITH(Schedule({{{1, 2}, 10}, {{1, 2, 3}, 20}}), Contains("stage 2"));
  CHECK_THROWS_WITH(Curriculum(Schedule::from_values("1,0.8", 10), DecayFunction::linear, 0.005, -1),
                    Contains("zeta"));
  CHECK_THROWS_WITH(Curriculum(Schedule::from_values("1,0.8", 10), DecayFunction::exponential, 0),
                    Contains("decay factor"));
}

TEST_CASE("a tabulated curriculum gives the bits of one computed on the fly", "[curriculum]") {
  // Stretching every decay step by 2^30 gives the same tau at t * 2^30, exactly, so the long
  // schedule (too long to tabulate) computes at those t what the short one looked up.
  const long stretch = 1L << 30;
  for (DecayFunction fn : kAll) {
    INFO(to_string(fn));
    const Curriculum small(Schedule::parse("1,16,8,4@40;0.5,3,2,1@64", 3), fn, 0.005, 0.1);
    const Curriculum large(Schedule::parse(fmt::format("1,16,8,4@{};0.5,3,2,1@{}", 40 * stretch,
                                                       64 * stretch), 3), fn, 0.005, 0.1);
    REQUIRE(small.tabulated());
    REQUIRE_FALSE(large.tabulated());
    for (long t = -3; t < 70; ++t) {
      INFO("t = " << t);
      const SpringDampers a = small.coefficients(t);
      const SpringDampers b = large.coefficients(t * stretch);
      CHECK(a.stiffness == b.stiffness);  // operator== on doubles: bit for bit (no NaN here)
      CHECK(a.damping == b.damping);
    }
  }
}

TEST_CASE("coefficients(t, out) reuses out's storage", "[curriculum]") {
  const Curriculum cl(Schedule::parse("1,8,2@5000;0.5,4,1@9000", 2));
  SpringDampers out;
  cl.coefficients(0, out);
  const double* k = out.stiffness.data();
  const double* d = out.damping.data();
  for (long t = 0; t < 10000; t += 37) cl.coefficients(t, out);
  CHECK(out.stiffness.data() == k);
  CHECK(out.damping.data() == d);
  CHECK(out.all_zero());  // t = 9990: past the end
}

TEST_CASE("fixed curriculum resume state: configuration only, checked on restore", "[curriculum]") {
  const Curriculum cl(Schedule::parse("1,8@5000;0.5,4@9000", 1), DecayFunction::quadratic, 0.01,
                      0.2);
  const nlohmann::json j = nlohmann::json::parse(cl.to_json().dump());  // through a file's text
  CHECK(j.at("type") == "schedule");
  std::unique_ptr<CurriculumPolicy> back = make_curriculum(j);
  for (long t : {0L, 1234L, 5000L, 8000L, 9000L})
    CHECK(back->coefficients(t).stiffness == cl.coefficients(t).stiffness);
  CHECK(back->describe() == cl.describe());

  Curriculum same(Schedule::parse("1,8@5000;0.5,4@9000", 1), DecayFunction::quadratic, 0.01, 0.2);
  CHECK_NOTHROW(same.from_json(j));
  Curriculum other(Schedule::parse("1,8@5000;0.5,4@9500", 1), DecayFunction::quadratic, 0.01, 0.2);
  CHECK_THROWS_WITH(other.from_json(j), Contains("schedule"));
  Curriculum linear(Schedule::parse("1,8@5000;0.5,4@9000", 1), DecayFunction::linear, 0.01, 0.2);
  CHECK_THROWS_WITH(linear.from_json(j), Contains("decay function"));
  CHECK_THROWS_WITH(same.from_json(AdaptiveCurriculum({1, 8}).to_json()), Contains("'adaptive'"));
  CHECK_THROWS_AS(make_curriculum(nlohmann::json::object()), UserError);
  CHECK_THROWS_AS(make_curriculum(nlohmann::json{{"type", "schedule"}}), UserError);
  nlohmann::json bad = j;
  bad["stages"][1]["decay_step"] = 9000.5;  // converting it to long would truncate (or be undefined)
  CHECK_THROWS_WITH(make_curriculum(bad), Contains("curriculum state decay_step = 9000.5 is not a whole number"));
}

TEST_CASE("the trainer can hold either curriculum through CurriculumPolicy", "[curriculum]") {
  std::vector<std::unique_ptr<CurriculumPolicy>> all;
  all.push_back(std::make_unique<Curriculum>(Schedule::from_values("1,0.8", 7000)));
  all.push_back(std::make_unique<AdaptiveCurriculum>(std::vector<double>{1, 0.8}));
  for (auto& p : all) {
    INFO(p->describe());
    CHECK(p->links() == 1);
    CHECK(p->coefficients(0).stiffness == std::vector<double>{1, 0.8});
    CHECK(p->level(0) == 1.0);
    CHECK_FALSE(p->finished(0));
  }
  // A fixed schedule ignores rollouts; the adaptive one withdraws help after a good one.
  for (auto& p : all) p->on_rollout(1.0);
  CHECK(all[0]->coefficients(0).stiffness == std::vector<double>{1, 0.8});
  CHECK(all[1]->coefficients(0).stiffness[1] == Approx(0.8 * 0.2));  // max_step 0.8 at score 1
}

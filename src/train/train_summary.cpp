#include "nlinkrl/train/train_summary.hpp"

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

int TrainSummary::reeval_passed() const {
  int n = 0;
  for (const auto& r : reeval) n += r.passed;
  return n;
}

int TrainSummary::reeval_tests() const {
  int n = 0;
  for (const auto& r : reeval) n += r.tests;
  return n;
}

nlohmann::json TrainSummary::to_json() const {
  nlohmann::json sets = nlohmann::json::array();
  for (const auto& r : reeval) sets.push_back({{"seed", r.seed}, {"passed", r.passed}, {"tests", r.tests}, {"pass", r.pass}});
  nlohmann::json j = {
      {"success", success},
      {"timesteps", timesteps},
      {"wall_s", wall_s},
      {"eval_passed", eval_passed},
      {"eval_stopped_early", eval_stopped_early},
      {"eval_tests", eval_tests},
      {"test_error", test_error_name(test_error)},
      {"evaluations", evaluations},
      {"seed", seed},
      {"links", links},
      {"action", action},
      {"copies", copies},
      {"curriculum", curriculum},
      {"reeval", sets},
      {"time_s", {{"rollouts", rollout_s}, {"updates", update_s}, {"evaluations", eval_s}, {"confirmations", confirm_s}}},
  };
  if (!attempts.empty()) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& a : attempts)
      list.push_back({{"seed", a.seed}, {"success", a.success}, {"timesteps", a.timesteps}, {"wall_s", a.wall_s},
                      {"evaluations", a.evaluations}});
    j["attempts"] = list;
  }
  return j;
}

TrainSummary TrainSummary::from_json(const nlohmann::json& j, const std::string& origin) {
  try {
    TrainSummary s;
    j.at("success").get_to(s.success);
    j.at("timesteps").get_to(s.timesteps);
    j.at("wall_s").get_to(s.wall_s);
    j.at("eval_passed").get_to(s.eval_passed);
    j.at("eval_stopped_early").get_to(s.eval_stopped_early);
    j.at("eval_tests").get_to(s.eval_tests);
    s.test_error = parse_test_error(j.at("test_error").get<std::string>(), "test_error");
    j.at("evaluations").get_to(s.evaluations);
    j.at("seed").get_to(s.seed);
    j.at("links").get_to(s.links);
    j.at("action").get_to(s.action);
    j.at("copies").get_to(s.copies);
    j.at("curriculum").get_to(s.curriculum);
    for (const auto& r : j.at("reeval"))
      s.reeval.push_back({r.at("seed").get<std::uint64_t>(), r.at("passed").get<int>(), r.at("tests").get<int>(),
                          r.at("pass").get<bool>()});
    const auto& t = j.at("time_s");
    t.at("rollouts").get_to(s.rollout_s);
    t.at("updates").get_to(s.update_s);
    t.at("evaluations").get_to(s.eval_s);
    s.confirm_s = t.value("confirmations", 0.0);  // summaries written before it was measured
    if (j.contains("attempts"))
      for (const auto& a : j.at("attempts"))
        s.attempts.push_back({a.at("seed").get<std::uint64_t>(), a.at("success").get<bool>(),
                              a.at("timesteps").get<long>(), a.at("wall_s").get<double>(),
                              a.at("evaluations").get<int>()});
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("{} is damaged: {}", origin, e.what()));
  }
}

}  // namespace nlinkrl

// The policy metadata reader's field checks (issue 38 class 11) against its writer: whatever
// meta.json parse_policy_meta accepts, the file policy_meta would write for the same model,
// task, kind, action and tests is accepted too and reads back as the same system; and the
// accessors eval, zone and animate call on accepted metadata throw nothing but UserError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_target.hpp"
#include "nlinkrl/io/policy_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlinkrl::fuzz::expect_only_user_errors([&] {
    const nlohmann::json meta = nlinkrl::parse_policy_meta(text, "fuzz.pt");
    const nlinkrl::PendulumModel model = nlinkrl::model_from_meta(meta);
    const int n_test = nlinkrl::n_test_from_meta(meta);
    nlinkrl::test_error_from_meta(meta);
    nlohmann::json again = nlinkrl::policy_meta(model, meta.at("kind").get<std::string>(),
                                                meta.at("action").get<std::string>(), n_test);
    for (const char* key : {"seed", "timesteps", "test_error"})
      if (meta.contains(key)) again[key] = meta.at(key);
    if (meta.at("task").contains("n_learn")) again["task"]["n_learn"] = meta.at("task").at("n_learn");
    nlohmann::json back;
    try {
      back = nlinkrl::parse_policy_meta(again.dump(), "again.pt");
    } catch (const nlinkrl::UserError&) {
      nlinkrl::fuzz::require(false, "the writer's metadata of an accepted file is refused");
    }
    const nlinkrl::PendulumModel model_back = nlinkrl::model_from_meta(back);
    nlinkrl::fuzz::require(model_back.links() == model.links() && model_back.dt() == model.dt() &&
                               model_back.task().force_max == model.task().force_max &&
                               model_back.options().integrator == model.options().integrator &&
                               model_back.options().friction_law == model.options().friction_law,
                           "the writer's metadata reads back as another system");
  });
  return 0;
}

// What a policy file decides for the commands that run one (eval, zone, animate): its test
// criterion and its system, each with the flags the user gave on top.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nlinkrl/io/policy_file.hpp"

namespace nlinkrl::cli {

CLI::Option* add_test_error_option(CLI::App& app, std::string& value, const std::string& default_text) {
  return app
      .add_option("--test-error", value,
                  "positions | state | cart-and-last: test error over x, phi (the paper's), over the full "
                  "state with the rates, or over x and the last link's angle (the authors' code) " + default_text)
      ->each([](const std::string& v) { parse_test_error(v, "--test-error"); });
}

TestError policy_test_error(const nlohmann::json& meta, const std::string& flag, const CLI::App& app) {
  if (app.count("--test-error")) return parse_test_error(flag, "--test-error");
  if (const auto recorded = test_error_from_meta(meta)) return *recorded;
  // Never a silent default: the file predates the choice (older runs were judged on the state).
  fmt::print(stderr, "nlinkrl: note: policy has no recorded test_error; using the paper's 'positions' "
                     "(--test-error state: the earlier full-state criterion)\n");
  return TestError::kPositions;
}

PolicySystem policy_system(const nlohmann::json& meta, const ModelOptions& flags, const CLI::App& app) {
  return {model_options_with_flags(model_options_from_meta(meta), flags, app), task_from_meta(meta),
          n_test_from_meta(meta)};
}

}  // namespace nlinkrl::cli

// nlinkrl: one executable, git-style subcommands (DESIGN.md "Layout").
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {
const char* git_commit();  // generated at build time (cmake/version.cmake)
}

namespace {

// Levenshtein distance: the suggestion for a mistyped command.
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace nlinkrl;
  CLI::App app{"nlinkrl: PPO with curriculum learning for N-link inverted pendulums on a cart"};
  app.require_subcommand(1);
  cli::Runner run;
  cli::add_train(app, run);
  cli::add_eval(app, run);
  cli::add_zone(app, run);
  cli::add_lqr(app, run);
  cli::add_sweep(app, run);
  cli::add_simulate(app, run);
  cli::add_bench(app, run);
  app.set_version_flag("--version",
                       fmt::format("nlinkrl {} (commit {}, {} build, {} ISA)", NLINKRL_VERSION, git_commit(),
                                   NLINKRL_BUILD_TYPE, NLINKRL_ISA_NAME));
  // A first word that is no command: name it and suggest the nearest (CLI11 would only say
  // that a subcommand is required).
  if (argc >= 2 && argv[1][0] != '-') {
    const std::string word = argv[1];
    std::string nearest;
    size_t best = std::string::npos;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
      if (sub->get_name() == word) {
        best = 0;
        break;
      }
      const size_t d = edit_distance(word, sub->get_name());
      if (d < best) best = d, nearest = sub->get_name();
    }
    if (best != 0) {
      fmt::print(stderr, "nlinkrl: error: unknown command '{}'; {}\n", word,
                 best <= 2 ? fmt::format("did you mean '{}'?", nearest) : "see 'nlinkrl --help'");
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
    return run ? run() : 0;
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    fmt::print(stderr, "nlinkrl: error: {}\n", e.what());
    return 2;
  } catch (const UserError& e) {
    fmt::print(stderr, "nlinkrl: error: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    const std::string what = e.what();  // LibTorch appends a backtrace: keep the first line
    const auto first = what.find_first_not_of("\n");
    fmt::print(stderr, "nlinkrl: internal error: {}\n",
               first == std::string::npos ? what : what.substr(first, what.find('\n', first) - first));
    return 1;
  }
}

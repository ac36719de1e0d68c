// nlinkrl: one executable, git-style subcommands (DESIGN.md "Layout").
#include <cstdio>
#include <exception>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/util/error.hpp"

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

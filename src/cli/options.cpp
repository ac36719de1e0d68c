// nlinkrl options: every training setting with its default, range, flag and help — the table
// that config files, `train`'s flags and --set all read (config/settings.hpp).
#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/config/settings.hpp"

namespace nlinkrl::cli {
namespace {
bool g_show_all = false;
}

void set_show_all_flags(bool all) { g_show_all = all; }
bool show_all_flags() { return g_show_all; }

void add_options(CLI::App& root, Runner& run) {
  auto* app = root.add_subcommand("options", "every training setting: default, range, flag and help (Markdown)");
  app->callback([&run] {
    run = [] {
      fmt::print("{}", settings_reference_markdown());
      return 0;
    };
  });
}

}  // namespace nlinkrl::cli

// nlinkrl: one executable, git-style subcommands (DESIGN.md "Layout").
#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/build_info.hpp"
#include "commands.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_dense.hpp"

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

// Integer options take exactly a decimal whole number their type can hold: CLI11 alone lets
// "-1" become 2^64-1 for an unsigned option and saturates a signed 64-bit one.
void make_integer_options_strict(CLI::App& app) {
  for (CLI::Option* opt : app.get_options()) {
    const std::string type = opt->get_type_name();
    if (type != "INT" && type != "UINT") continue;
    const bool is_unsigned = type == "UINT";
    opt->check(CLI::Validator(
        [is_unsigned](std::string& token) -> std::string {
          const char* range = is_unsigned ? "0..18446744073709551615" : "-9223372036854775808..9223372036854775807";
          const std::string bad = "'" + token + "' is not a whole number in " + range;
          const size_t digits_from = !is_unsigned && !token.empty() && token[0] == '-' ? 1 : 0;
          if (token.size() == digits_from) return bad;
          for (size_t i = digits_from; i < token.size(); ++i)
            if (token[i] < '0' || token[i] > '9') return bad;
          errno = 0;
          if (is_unsigned) std::strtoull(token.c_str(), nullptr, 10);
          else std::strtoll(token.c_str(), nullptr, 10);
          return errno == ERANGE ? bad : std::string();
        },
        "", "whole number"));
  }
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) make_integer_options_strict(*sub);
}

// A text option given as "" is an error, not its default: `train --out ""` used to write to
// runs/<N>link_seed<S>, `--trace ""` wrote nothing. Every string option and positional, so
// a new one is covered without a line of its own.
void refuse_empty_text_options(CLI::App& app) {
  for (CLI::Option* opt : app.get_options()) {
    if (opt->get_type_name().rfind("TEXT", 0) != 0 || opt->get_expected_max() == 0) continue;
    opt->check(CLI::Validator(
        [](std::string& token) -> std::string {
          return token.empty() ? "an empty value is not allowed (leave the option out for its default)" : "";
        },
        "", "non-empty"));
  }
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) refuse_empty_text_options(*sub);
}

// An error line shows the user's bytes, not raw control characters or broken UTF-8: those
// become \xNN.
std::string printable(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    bool ok = len > 0 && i + len <= s.size() && (len > 1 || (c >= 0x20 && c != 0x7f) || c == '\t');
    for (size_t k = 1; ok && k < len; ++k) ok = (static_cast<unsigned char>(s[i + k]) & 0xC0) == 0x80;
    if (ok) {
      out.append(s, i, len);
      i += len;
    } else {
      out += fmt::format("\\x{:02x}", c);
      ++i;
    }
  }
  return out;
}

// Long messages are cut (a value quoted whole could be megabytes); the readers quote
// excerpts, this is the backstop.
constexpr std::size_t kMaxMessage = 1000;

int fail(const std::string& message, int code = 2) {
  const std::string shown = message.size() <= kMaxMessage
                                ? message
                                : fmt::format("{}... ({} bytes)", message.substr(0, kMaxMessage), message.size());
  fmt::print(stderr, "nlinkrl: {}\n", printable(shown));
  return code;
}

// Output that cannot be written is a failed command (`eval --json > /dev/full`).
int finish(int code) {
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
    const int err = errno;
    return fail(fmt::format("error: cannot write the standard output: {}", std::strerror(err)));
  }
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace nlinkrl;
  CLI::App app{"nlinkrl: PPO with curriculum learning for N-link inverted pendulums on a cart"};
  app.require_subcommand(1);
  cli::Runner run;
  cli::set_show_all_flags(std::any_of(argv, argv + argc, [](const char* a) { return std::strcmp(a, "--help-all") == 0; }));
  cli::add_train(app, run);
  cli::add_options(app, run);
  cli::add_eval(app, run);
  cli::add_zone(app, run);
  cli::add_animate(app, run);
  cli::add_lqr(app, run);
  cli::add_sweep(app, run);
  cli::add_simulate(app, run);
  cli::add_bench(app, run);
  cli::add_export(app, run);
  cli::add_robustness(app, run);
  // The kernels' width is chosen once, here, so that a bad NLINKRL_KERNELS fails before any work.
  fixed::Kernels kernels;
  try {
    kernels = fixed::kernels();
  } catch (const UserError& e) {
    return fail(fmt::format("error: {}", e.what()));
  }
  app.set_version_flag("--version",
                       fmt::format("nlinkrl {} (commit {}, {} build, {} ISA, {} kernels)", NLINKRL_VERSION, git_commit(),
                                   NLINKRL_BUILD_TYPE, NLINKRL_ISA_NAME, fixed::kernels_name(kernels)));
  make_integer_options_strict(app);
  refuse_empty_text_options(app);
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
    if (best != 0)
      return fail(fmt::format("error: unknown command '{}'; {}", word,
                              best <= 2 ? fmt::format("did you mean '{}'?", nearest) : "see 'nlinkrl --help'"));
  }
  // `--out=` would reach CLI11 as a missing value ("1 required TEXT missing"); it is the same
  // empty value as `--out ""`.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") break;
    if (a.size() > 3 && a.rfind("--", 0) == 0 && a.find('=') == a.size() - 1)
      return fail(fmt::format("error: {}: an empty value is not allowed (leave the option out for its default)",
                              a.substr(0, a.size() - 1)));
  }
  try {
    app.parse(argc, argv);
    return finish(run ? run() : 0);
  } catch (const CLI::CallForHelp& e) {
    return finish(app.exit(e));
  } catch (const CLI::CallForAllHelp& e) {
    return finish(app.exit(e));
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return finish(app.exit(e));
    return fail(fmt::format("error: {}", e.what()));
  } catch (const UserError& e) {
    return fail(fmt::format("error: {}", e.what()));
  } catch (const std::bad_alloc&) {
    // Every size a user gives is capped, so this is a machine without the memory for the input.
    return fail("error: out of memory: the input asks for more memory than this machine has");
  } catch (const nlohmann::json::exception& e) {
    // A JSON file of the wrong shape that a reader did not check field by field.
    return fail(fmt::format("error: a JSON input has the wrong shape: {}", e.what()));
  } catch (const std::exception& e) {
    const std::string what = e.what();  // LibTorch appends a backtrace: keep the first line
    const auto first = what.find_first_not_of("\n");
    return fail(fmt::format("internal error: {}",
                            first == std::string::npos ? what : what.substr(first, what.find('\n', first) - first)),
                1);
  }
}

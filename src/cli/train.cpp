// nlinkrl train: PPO (+ curriculum) until the evaluation passes or the budget is spent.
#include <filesystem>
#include <map>
#include <optional>
#include <memory>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "commands.hpp"
#include "nlinkrl/config/preset.hpp"
#include "nlinkrl/config/settings.hpp"
#include "nlinkrl/io/torch_plugin.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/same_file.hpp"

namespace nlinkrl::cli {
namespace {

// The flags that are not settings; the settings' own flags are made from the table
// (config/settings.hpp) and keep the user's text until it is applied over the config.
struct TrainFlags {
  int links = 1;
  std::string out, config_file, preset, resume;
  std::vector<std::string> sets;  // --set section.key=value
  std::map<std::string, std::string> texts;  // flag -> the text given
  std::map<std::string, bool> switches;      // switch flags given alone
  int threads = 1;
  bool quiet = false;
};

// An option's --name, also for the flags --help hides (CLI11 names a hidden option "").
std::string flag_name(const CLI::Option* o) {
  return o->get_lnames().empty() ? o->get_name() : "--" + o->get_lnames().front();
}

// A curriculum flag the resolved curriculum would not read is a mistake to report, not a value
// to drop silently: decay flags with --cl-adaptive (which has no clock), adaptive flags without
// it, --cl-decay-steps beside a schedule (whose stages carry their own), and any of them
// without a curriculum at all.
void reject_ignored_curriculum_flags(const CurriculumConfig& cl, const CLI::Option* decay_steps,
                                     std::initializer_list<const CLI::Option*> decay,
                                     std::initializer_list<const CLI::Option*> adaptive,
                                     std::initializer_list<const CLI::Option*> either) {
  const auto first_given = [](std::initializer_list<const CLI::Option*> opts) -> const CLI::Option* {
    for (const auto* o : opts)
      if (o->count() > 0) return o;
    return nullptr;
  };
  const bool none = cl.values.empty() && cl.schedule.empty();
  for (const auto list : {{decay_steps}, decay, adaptive, either})
    if (const auto* o = first_given(list); o != nullptr && none && !cl.adaptive)
      throw UserError(fmt::format("{} needs a curriculum (--cl-values or --cl-schedule)", flag_name(o)));
  if (const auto* o = decay_steps->count() > 0 ? decay_steps : first_given(decay); o != nullptr && cl.adaptive)
    throw UserError(fmt::format("{} does not apply to --cl-adaptive, which has no decay steps or decay function",
                                flag_name(o)));
  if (const auto* o = first_given(adaptive); o != nullptr && !cl.adaptive)
    throw UserError(fmt::format("{} applies only with --cl-adaptive", flag_name(o)));
  if (decay_steps->count() > 0 && !cl.schedule.empty())
    throw UserError(fmt::format("{} does not apply to --cl-schedule, whose stages give their own (VALUES@T)",
                                flag_name(decay_steps)));
}

// A resumed run is the run its config.toml describes: a flag that would change it (or write it
// elsewhere) is refused, never silently dropped. Only the budget may grow (--max-steps: the
// same run, continued further, and config.toml records it).
TrainConfig resumed_config(const TrainFlags& f, const CLI::App& app) {
  for (const CLI::Option* o : app.get_options())
    if (o->count() > 0 && flag_name(o) != "--resume" && flag_name(o) != "--quiet" &&
        flag_name(o) != "--threads" && flag_name(o) != "--max-steps")
      throw UserError(fmt::format("{} cannot be given with --resume: the run continues as its config.toml "
                                  "says (only --max-steps, --threads and --quiet may be added)",
                                  flag_name(o)));
  const std::string file = f.resume + "/config.toml";
  if (!std::filesystem::exists(file)) throw UserError(fmt::format("'{}' has no config.toml", f.resume));
  TrainConfig c = TrainConfig::from_toml_file(file);
  // A run started before the choice existed was judged on the full state; it goes on so.
  if (!toml::parse_file(file).at_path("eval.test_error")) {
    c.eval.test_error = test_error_name(TestError::kState);
    fmt::print(stderr, "nlinkrl: note: {} has no eval.test_error (written before the choice); the run "
                       "continues with 'state', its criterion so far\n", file);
  }
  return c;
}

// The flags the user gave over the config (each only if given), then --set, in order.
void apply_flags(TrainConfig& c, const TrainFlags& f, const CLI::App& app) {
  const std::string integrator_before = c.model.integrator;
  for (const Setting& s : settings(c)) {
    if (!*s.flag || app.count(s.flag) == 0) continue;
    if (s.switch_flag) set_from_text(s, "true", s.flag);
    else set_from_text(s, f.texts.at(s.flag), s.flag);
  }
  // Substeps recorded for another integrator are that integrator's: take the new one's default.
  if (app.count("--integrator") && c.model.integrator != integrator_before && !app.count("--substeps"))
    c.model.substeps = 0;
  for (const std::string& assignment : f.sets) {
    const auto eq = assignment.find('=');
    const std::string key = assignment.substr(0, eq);
    if (eq == std::string::npos || key.empty())
      throw UserError(fmt::format("--set '{}': expected section.key=value", assignment));
    bool found = false;
    for (const Setting& s : settings(c))
      if (s.name() == key) {
        set_from_text(s, assignment.substr(eq + 1), "--set " + key);
        found = true;
      }
    if (!found) throw UserError(fmt::format("--set: unknown setting '{}' (`nlinkrl options` lists them)", key));
  }
  reject_ignored_model_flags(c.model, app);
  const auto opt = [&app](const char* name) { return app.get_option(name); };
  reject_ignored_curriculum_flags(c.curriculum, opt("--cl-decay-steps"), {opt("--cl-function"), opt("--cl-factor")},
                                  {opt("--cl-min-step"), opt("--cl-max-step"), opt("--cl-floor")},
                                  {opt("--cl-damping"), opt("--cl-adaptive")});
}

int run_train(const TrainFlags& f, const CLI::App& app) {
  use_threads(f.threads);
  TrainConfig c;
  if (!f.resume.empty()) {
    c = resumed_config(f, app);
  } else {
    // The layers in order: preset (its values for this N), config file, then the flags.
    std::vector<ConfigLayer> layers;
    std::optional<ConfigLayer> file;
    if (!f.config_file.empty()) file = config_file_layer(f.config_file);
    int links = app.count("--links") ? f.links : 1;
    if (!app.count("--links") && file)
      if (const auto* n = file->table.at_path("model.links").node()) links = n->value<int>().value_or(1);
    if (!f.preset.empty()) layers = preset_layers(f.preset, links);
    if (file) layers.push_back(*file);
    c = layers.empty() ? TrainConfig::defaults(f.links) : config_from_layers(layers, app.count("--links") ? f.links : 0);
  }
  apply_flags(c, f, app);
  std::string dir = f.resume.empty() ? f.out : f.resume;
  if (dir.empty()) dir = fmt::format("runs/{}link_seed{}", c.model.links, c.seed);
  refuse_output_overwriting({{"--config", f.config_file}}, {{"--out", dir + "/config.toml"}});
  TrainOptions opt;
  opt.quiet = f.quiet;
  // LibTorch writes the checkpoints' and the final policy files: it loads meanwhile, off the
  // training's path (the first write waits for it).
  preload_torch_plugin();
  train(c, dir, !f.resume.empty(), opt);
  return 0;
}

}  // namespace

// A setting's flag line: its help, then its range or choices and the default without a preset.
std::string flag_help(const Setting& s) {
  std::string extra = s.range_text();
  if (std::holds_alternative<bool*>(s.ptr) && !s.switch_flag) extra = "on or off";
  const std::string value = value_text(s);
  if (!s.switch_flag) extra += (extra.empty() ? "" : "; ") + std::string("default ") + value;
  return extra.empty() ? s.help : fmt::format("{} ({})", s.help, extra);
}

// What the flag takes, for the help's second column.
std::string flag_type(const Setting& s) {
  if (const auto* c = std::get_if<ChoiceRef>(&s.ptr)) {
    std::string names;
    for (const auto& n : c->names()) names += (names.empty() ? "" : "|") + n;
    return names;
  }
  if (std::holds_alternative<bool*>(s.ptr)) return "on|off";
  const std::string t = s.type_name();
  return t == "number" ? "X" : t == "integer" ? "N" : "TEXT";
}

void add_train(CLI::App& root, Runner& run) {
  auto f = std::make_shared<TrainFlags>();
  auto* app = root.add_subcommand("train", "train a PPO controller (paper 2.2-2.5); writes a run directory");
  // The everyday flags by group; --help-all shows the rest (hidden from --help).
  const auto group = [](const char* name, bool everyday) { return everyday || show_all_flags() ? name : ""; };
  app->add_option("--links", f->links, "number of pendulum links N (selects the task's values)")
      ->capture_default_str()->group("Run");
  app->add_option("--preset", f->preset, "paper (the default), paper_code or robust: presets/NAME.toml")->group("Run");
  app->add_option("--config", f->config_file, "a TOML file of settings, over the preset (`nlinkrl options`)")
      ->check(CLI::ExistingFile)->group("Run");
  app->add_option("--out", f->out, "run directory (default runs/<links>link_seed<seed>)")->group("Run");
  app->add_option("--resume", f->resume, "continue the run in this directory from its last checkpoint")
      ->check(CLI::ExistingDirectory)->group("Run");
  TrainConfig defaults = TrainConfig::defaults(1);
  for (const Setting& s : settings(defaults)) {
    if (!*s.flag) continue;
    CLI::Option* o = s.switch_flag ? app->add_flag(s.flag, f->switches[s.flag], flag_help(s))
                                   : app->add_option(s.flag, f->texts[s.flag], flag_help(s));
    o->group(group(group_name(s.group), s.everyday));
    if (!s.switch_flag) o->type_name(flag_type(s));
  }
  app->add_option("--set", f->sets, "section.key=value: any setting (`nlinkrl options`), after the flags; repeatable")
      ->group("Run");
  app->add_option("--threads", f->threads, "LibTorch/OpenBLAS threads (1 keeps runs deterministic)")
      ->capture_default_str()->group(group("Run", false));
  app->add_flag("--quiet", f->quiet, "no progress lines")->group(group("Run", false));
  app->add_flag_callback("--help-all", [] { throw CLI::CallForHelp(); }, "every flag (--help shows the everyday ones)");
  app->callback([f, app, &run] { run = [f, app] { return run_train(*f, *app); }; });
}

}  // namespace nlinkrl::cli

// Every setting of a training, written once: section, key, where it lives in a TrainConfig,
// its range or choices, its help line and its flag. The config loader and writer, the key
// list, the range checks, `train`'s flags (and --set), `nlinkrl options` and docs/options.md
// are all made from this one table (src/config/settings.cpp).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/util/choice.hpp"

namespace nlinkrl {

// A Choice<E> of any enum, seen through its name.
struct ChoiceRef {
  void* target = nullptr;
  const char* (*get)(const void*) = nullptr;
  void (*set)(void*, std::string_view text, std::string_view what) = nullptr;
  std::string (*alternatives)() = nullptr;
  std::vector<std::string> (*names)() = nullptr;
};

template <class E>
ChoiceRef choice_ref(Choice<E>& c) {
  ChoiceRef r;
  r.target = &c;
  r.get = [](const void* p) { return static_cast<const Choice<E>*>(p)->name(); };
  r.set = [](void* p, std::string_view text, std::string_view what) {
    *static_cast<Choice<E>*>(p) = Choice<E>(Choice<E>::parse(text, what));
  };
  r.alternatives = &Choice<E>::alternatives;
  r.names = [] {
    std::vector<std::string> out;
    for (const char* n : ChoiceNames<E>::names) out.emplace_back(n);
    return out;
  };
  return r;
}

using SettingPtr = std::variant<double*, int*, long*, bool*, std::string*, std::uint64_t*, ChoiceRef>;

// Where `train --help` shows a flag; --help-all shows every flag.
enum class SettingGroup { kRun, kPpo, kEval, kCurriculum, kModel, kTask };
const char* group_name(SettingGroup g);

struct Setting {
  const char* section;
  const char* key;
  SettingPtr ptr;
  const char* help;
  SettingGroup group = SettingGroup::kRun;
  const char* flag = "";   // e.g. "--eval-trigger"; "" = only a config file or --set
  bool everyday = false;   // listed by `train --help` (the rest by --help-all)
  bool switch_flag = false;  // a boolean flag given alone (--cl-adaptive), not with on|off
  // Numbers: the closed (or open) interval a value must lie in; checked by validate(). A
  // setting without one is checked where it is used (the model's and the task's values by
  // PendulumModel, the curriculum's by make_curriculum).
  bool bounded = false;
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  const char* note = "";  // a range's remark, e.g. "0: the task's x_init"
  std::vector<std::string> choices;  // a text setting's allowed values (empty: any text)

  Setting& in(double l, double h) { bounded = true; lo = l; hi = h; return *this; }
  Setting& above(double l) { bounded = true; lo = l; lo_open = true; return *this; }
  Setting& at_least(double l) { bounded = true; lo = l; return *this; }
  Setting& open_lo() { lo_open = true; return *this; }
  Setting& open_hi() { hi_open = true; return *this; }
  Setting& with_note(const char* n) { note = n; return *this; }
  Setting& with_flag(const char* f, bool shown = false) { flag = f; everyday = shown; return *this; }
  Setting& as_switch() { switch_flag = true; return *this; }
  Setting& one_of(std::vector<std::string> names) { choices = std::move(names); return *this; }

  std::string name() const { return std::string(section) + "." + key; }
  std::string range_text() const;  // "in (0, 1]", "in 1..100 (0: ...)", "> 0", "one of a, b"
  std::string type_name() const;   // number, integer, boolean, text, or the choices
};

// The table over `c` (pointers into it), in the order of docs/options.md.
std::vector<Setting> settings(TrainConfig& c);

// Sets one value from its text (a flag's or --set's): numbers, true/false (also on/off),
// names; UserError "<what>: ..." naming the setting.
void set_from_text(const Setting& s, const std::string& text, const std::string& what);
// The value as text, as config.toml writes it.
std::string value_text(const Setting& s);
// The range check of a bounded setting: UserError "<section.key> must be <range>, got <v>".
void check_range(const Setting& s);

// docs/options.md: every setting with its default (for 1 link; per-N task values noted),
// range or choices, flag and help.
std::string settings_reference_markdown();

}  // namespace nlinkrl

// A setting with a few allowed values: an enum in the code, a name in files and on the
// command line. Each enum has one name table, ChoiceNames<E>::names, indexed by its values
// (0, 1, ...); the config loader, the flags, the docs and the error messages all read it.
//   Choice<Schedule> s = "linear";   // a name that is not in the table throws UserError
//   if (s == Schedule::kLinear) ...  // the loop compares enums, never strings
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

template <class E>
struct ChoiceNames;  // specialised next to each enum: static constexpr std::array<const char*, N> names

template <class E>
class Choice {
 public:
  constexpr Choice(E e = E{}) : e_(e) {}
  Choice(std::string_view name) : e_(parse(name, "value")) {}  // NOLINT: names read as values
  Choice(const char* name) : Choice(std::string_view(name)) {}
  Choice(const std::string& name) : Choice(std::string_view(name)) {}

  constexpr operator E() const { return e_; }
  constexpr E value() const { return e_; }
  const char* name() const { return ChoiceNames<E>::names[static_cast<std::size_t>(e_)]; }

  friend bool operator==(const Choice& a, std::string_view b) { return b == a.name(); }
  friend bool operator!=(const Choice& a, std::string_view b) { return !(a == b); }
  friend bool operator==(const Choice& a, E b) { return a.e_ == b; }
  friend bool operator!=(const Choice& a, E b) { return a.e_ != b; }

  // UserError "<what> must be a, b or c, got 'x'" for a name not in the table.
  static E parse(std::string_view text, std::string_view what) {
    const auto& names = ChoiceNames<E>::names;
    for (std::size_t i = 0; i < names.size(); ++i)
      if (text == names[i]) return static_cast<E>(i);
    throw UserError(fmt::format("{} must be {}, got '{}'", what, alternatives(), text));
  }
  // "a, b or c"
  static std::string alternatives() {
    const auto& names = ChoiceNames<E>::names;
    std::string out;
    for (std::size_t i = 0; i < names.size(); ++i)
      out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + std::string(names[i]);
    return out;
  }

 private:
  E e_;
};

}  // namespace nlinkrl

template <class E>
struct fmt::formatter<nlinkrl::Choice<E>> : fmt::formatter<std::string_view> {
  template <class Context>
  auto format(const nlinkrl::Choice<E>& c, Context& ctx) const {
    return fmt::formatter<std::string_view>::format(c.name(), ctx);
  }
};

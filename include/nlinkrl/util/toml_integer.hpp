// Reading a TOML integer without undefined behaviour: the one rule shared by the config
// loader (src/config/train_config.cpp) and the sweep spec (src/sweep/sweep_spec.cpp).
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

// The node's value if it is a TOML integer, nothing for any other node. is_integer() comes
// first: value<int64_t>() of a float node converts it, undefined for 1e280 (found by
// tools/fuzz.sh; tests/fuzz/regressions/config).
inline std::optional<std::int64_t> toml_integer(const toml::node& n) {
  return n.is_integer() ? n.value<std::int64_t>() : std::nullopt;
}

// A TOML integer into its real type T: a value T cannot hold is an error, never a wrap.
template <class T>
T toml_integer_as(const toml::node& n, const std::string& at) {
  const auto v = toml_integer(n);
  if (!v) throw UserError(fmt::format("{} must be an integer", at));
  if (*v < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
      *v > static_cast<std::int64_t>(std::numeric_limits<T>::max()))
    throw UserError(fmt::format("{} = {} is out of range ({}..{})", at, *v, std::numeric_limits<T>::min(),
                                std::numeric_limits<T>::max()));
  return static_cast<T>(*v);
}

}  // namespace nlinkrl

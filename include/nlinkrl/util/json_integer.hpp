// Reading a JSON integer without undefined behaviour: the JSON counterpart of toml_integer.hpp,
// shared by every reader of a file nlinkrl wrote (policy meta.json, resume files, curriculum
// state). nlohmann's get<int>() of a float converts it, undefined for 3.3e81 (found by
// tools/fuzz.sh; tests/fuzz/regressions/policy_meta), and wraps 2^32 + 1 silently.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

// The value as T if it is a JSON integer that T holds; UserError naming `at` otherwise.
template <class T>
T json_integer_as(const nlohmann::json& v, const std::string& at) {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>);
  bool in_range = false;
  if (v.is_number_unsigned()) {
    in_range = v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<T>::max());
  } else if (v.is_number_integer()) {
    const std::int64_t i = v.get<std::int64_t>();
    if constexpr (std::is_signed_v<T>)
      in_range = i >= std::numeric_limits<T>::min() && i <= std::numeric_limits<T>::max();
    else
      in_range = i >= 0 && static_cast<std::uint64_t>(i) <= std::numeric_limits<T>::max();
  }
  if (!in_range)
    throw UserError(fmt::format("{} = {} is not a whole number in {}..{}", at, v.dump(),
                                +std::numeric_limits<T>::min(), +std::numeric_limits<T>::max()));
  return v.get<T>();
}

// An array of such integers; any other value, or any element T cannot hold, is a UserError.
template <class T>
std::vector<T> json_integers_as(const nlohmann::json& v, const std::string& at) {
  if (!v.is_array()) throw UserError(fmt::format("{} is not an array", at));
  std::vector<T> out;
  out.reserve(v.size());
  for (size_t i = 0; i < v.size(); ++i) out.push_back(json_integer_as<T>(v[i], fmt::format("{}[{}]", at, i)));
  return out;
}

}  // namespace nlinkrl

// Shared by the libFuzzer targets: what counts as a finding. A parser of user input may reject
// it only with UserError (the CLI's one-line error, exit 2); any other exception reaches main's
// "internal error" path, so it aborts here like a crash, as do ASan and UBSan reports.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl::fuzz {

template <class F>
void expect_only_user_errors(F&& body) {
  try {
    body();
  } catch (const UserError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: exception other than UserError: %s\n", e.what());
    std::abort();
  }
}

// A property the input must keep (e.g. a round trip): report and abort, never assert (NDEBUG).
inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: property violated: %s\n", what);
    std::abort();
  }
}

}  // namespace nlinkrl::fuzz

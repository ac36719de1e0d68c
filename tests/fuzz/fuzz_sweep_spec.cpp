// `nlinkrl sweep SPEC.toml`: SweepSpec::from_string, then what a sweep asks of a spec (its
// columns, size, the first and last cell's config, the canonical text read back).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_target.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlinkrl::fuzz::expect_only_user_errors([&] {
    const auto spec = nlinkrl::SweepSpec::from_string(text, "fuzz.toml");
    spec.axis_columns();
    const long n = spec.size();
    nlinkrl::fuzz::require(n >= 0, "size() >= 0");
    // spec.toml is what a re-run reads: it must parse to the same grid.
    const auto again = nlinkrl::SweepSpec::from_string(spec.canonical(), "spec.toml");
    nlinkrl::fuzz::require(again.size() == n && again.canonical() == spec.canonical(),
                           "canonical spec reads back to the same grid");
    if (n > 0) {
      spec.cell(0);
      spec.cell(n - 1);
    }
  });
  return 0;
}

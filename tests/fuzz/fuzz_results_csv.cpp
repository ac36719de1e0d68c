// results.csv as a re-run and a merge read it (issue 38 class 12: parse_results with the
// spec's results_row_check), for a fixed 2 x 2 spec (tests/regressions/results_csv/spec.toml's
// grid). Properties: only UserError; a row accepted is a cell of the grid with the spec's
// labels; the accepted rows written again (join_csv) read back as the same rows.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_target.hpp"
#include "nlinkrl/sweep/results_file.hpp"
#include "nlinkrl/sweep/sweep_runner.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"

namespace {

const nlinkrl::SweepSpec& fuzz_spec() {
  static const nlinkrl::SweepSpec spec = nlinkrl::SweepSpec::from_string(
      "[sweep]\ncases = 2\n[fixed.run]\nmax_steps = 2560\n[fixed.eval]\nreeval_sets = 0\n"
      "[[axis]]\nkey = \"action\"\nvalues = [\"continuous\", \"discrete\"]\n",
      "fuzz_spec.toml");
  return spec;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto& spec = fuzz_spec();
  const std::string header = nlinkrl::join_csv(nlinkrl::results_header(spec));
  nlinkrl::fuzz::expect_only_user_errors([&] {
    int torn = 0;
    const auto rows = nlinkrl::parse_results(text, "fuzz.csv", header, nlinkrl::results_row_check(spec), &torn);
    nlinkrl::fuzz::require(torn == 0 || torn == 1, "more than one torn line");
    std::string again = header + "\n";
    for (const auto& r : rows) {
      nlinkrl::fuzz::require(r.cell >= 0 && r.cell < spec.size(), "a row outside the grid was accepted");
      nlinkrl::fuzz::require(r.fields[1] == spec.labels(r.cell)[0], "a row with another cell's label was accepted");
      again += nlinkrl::join_csv(r.fields) + "\n";
    }
    int torn_again = -1;
    const auto back = nlinkrl::parse_results(again, "again.csv", header, nlinkrl::results_row_check(spec), &torn_again);
    nlinkrl::fuzz::require(torn_again == 0 && back.size() == rows.size(), "accepted rows do not read back");
    for (std::size_t i = 0; i < rows.size(); ++i)
      nlinkrl::fuzz::require(back[i].fields == rows[i].fields, "accepted rows read back changed");
  });
  return 0;
}

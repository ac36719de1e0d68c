// What a training prints on stdout (nothing with --quiet): the start line, one line per
// rollout, the end; progress.csv holds the same numbers in full.
#pragma once

#include <cstdint>
#include <string>

#include "nlinkrl/train/progress_row.hpp"
#include "nlinkrl/train/train_summary.hpp"

namespace nlinkrl {

class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet) : quiet_(quiet) {}
  // "nlinkrl train: 1 links, continuous actions, seed 0, budget ... timesteps, 1 copy" + `extras`.
  void start(int links, const std::string& action, std::uint64_t seed, long budget, int copies,
             const std::string& extras) const;
  // The row's numbers; the curriculum's level if there is one; eval_text (empty: no evaluation).
  void rollout(const ProgressRow& row, bool curriculum, const std::string& eval_text) const;
  void finish(const TrainSummary& summary, const std::string& run_dir) const;

 private:
  bool quiet_;
};

}  // namespace nlinkrl

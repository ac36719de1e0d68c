#include "nlinkrl/train/progress_printer.hpp"

#include <cstdio>

#include <fmt/format.h>

namespace nlinkrl {

void ProgressPrinter::start(int links, const std::string& action, std::uint64_t seed, long budget, int copies,
                            const std::string& extras) const {
  if (quiet_) return;
  fmt::print("nlinkrl train: {} links, {} actions, seed {}, budget {} timesteps, {} cop{}{}\n", links, action, seed,
             budget, copies, copies == 1 ? "y" : "ies", extras);
}

void ProgressPrinter::rollout(const ProgressRow& row, bool curriculum, const std::string& eval_text) const {
  if (quiet_) return;
  const PpoLosses& l = row.losses;
  fmt::print("t {:>7} | reward {:.3f} | loss {:.4g} (pg {:.3g} vf {:.3g}) | std {:.3f}{} | {:.0f} steps/s{}\n",
             row.timesteps, row.mean_reward, l.loss, l.policy_loss, l.value_loss, row.policy_std,
             curriculum ? fmt::format(" | cl {:.3f}", row.cl_level) : "", row.steps_per_s, eval_text);
  std::fflush(stdout);
}

void ProgressPrinter::finish(const TrainSummary& s, const std::string& run_dir) const {
  if (quiet_) return;
  fmt::print("nlinkrl train: {} after {} timesteps in {:.2f} s; re-evaluation passes:", s.success ? "SUCCESS" : "no success",
             s.timesteps, s.wall_s);
  for (const auto& r : s.reeval) fmt::print(" {}/{}", r.passed, r.tests);
  fmt::print("\n  {}/policy.pt, summary.json, progress.csv, config.toml\n", run_dir);
}

}  // namespace nlinkrl

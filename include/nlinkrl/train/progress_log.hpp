// A run's progress.csv: one ProgressRow per rollout, the whole file rewritten atomically after
// each; on resume the rows up to the checkpoint's rollout are taken back as they were written.
#pragma once

#include <string>
#include <vector>

#include "nlinkrl/train/progress_row.hpp"

namespace nlinkrl {

class ProgressLog {
 public:
  explicit ProgressLog(std::string path) : path_(std::move(path)) {}
  // Appends the row and rewrites the file: fsync'ed when `durable` (before each checkpoint, so
  // that a checkpoint never has fewer rows on disk than rollouts), else only renamed (an fsync
  // per rollout cost 7 % of a 3-link training).
  void append(const ProgressRow& row, bool durable);
  // The file's first `rollouts` rows; UserError if it has fewer (the run folder is damaged).
  void restore(int rollouts);

 private:
  void save(bool durable) const;
  std::string path_;
  std::vector<std::string> rows_;
};

}  // namespace nlinkrl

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
  void append(const ProgressRow& row);  // and writes the file
  // The file's first `rollouts` rows; UserError if it has fewer (the run folder is damaged).
  void restore(int rollouts);

 private:
  void save() const;
  std::string path_;
  std::vector<std::string> rows_;
};

}  // namespace nlinkrl

#include "nlinkrl/train/progress_log.hpp"

#include <fstream>

#include <fmt/format.h>

#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

void ProgressLog::append(const ProgressRow& row, bool durable) {
  rows_.push_back(row.csv());
  save(durable);
}

void ProgressLog::save(bool durable) const {
  std::string text = std::string(ProgressRow::header()) + "\n";
  for (const auto& r : rows_) text += r + "\n";
  write_file_atomic(path_, text, durable ? Durability::kSynced : Durability::kRenamed);
}

void ProgressLog::restore(int rollouts) {
  rows_.clear();
  std::ifstream in(path_);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line))
    if (!line.empty()) rows_.push_back(line);
  if (static_cast<int>(rows_.size()) < rollouts)
    throw UserError(fmt::format("'{}' has {} rows, its checkpoint {} rollouts: the run folder is damaged", path_,
                                rows_.size(), rollouts));
  rows_.resize(rollouts);
}

}  // namespace nlinkrl

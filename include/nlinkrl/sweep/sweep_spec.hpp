// A sweep specification (DESIGN.md "Sweeps", paper 4): fixed training settings plus the axes
// to vary; the grid is their Cartesian product, the first axis outermost and the cases
// (seeds) innermost, so every cell has a stable index for resuming, sharding and merging.
//
//   [sweep]
//   cases = 10                 # seeds first_seed .. first_seed+cases-1 (the innermost axis)
//   preset = "robust"          # optional: every cell starts from the preset (for its links)
//   [fixed.eval]               # any [section] key of a training config (docs: `train --config`)
//   reeval_sets = 0
//   [[axis]]
//   key = "curriculum.values"  # "section.key" or an alias (links, action, seed, values, ...)
//   pattern = "1,4n,n"         # optional: each n gives one value
//   n = { start = 1, stop = 10, step = 1 }
//   [[axis]]
//   key = "curriculum.decay_steps"
//   values = [5000, 10000]     # or range = { start, stop, step } / { start, stop, count, log }
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "nlinkrl/config/train_config.hpp"

namespace nlinkrl {

using SweepValue = std::variant<std::int64_t, double, bool, std::string>;

struct SweepAxis {
  std::string key;                   // canonical "section.key" of the training config
  std::vector<SweepValue> values;    // what the config gets, one per grid position
  std::vector<std::string> labels;   // the same as written in results.csv (no commas)
  std::vector<std::string> n_labels; // pattern axes: the n of each value (column "<key>.n")
};

struct SweepCell {
  long index = 0;                    // position in the full grid, 0-based
  std::vector<std::string> labels;   // one per results.csv axis column
  TrainConfig config;
};

class SweepSpec {
 public:
  static SweepSpec from_file(const std::string& path);
  static SweepSpec from_string(const std::string& text, const std::string& origin);

  const std::string& canonical() const { return canonical_; }  // normalised text (spec.toml)
  const std::vector<SweepAxis>& axes() const { return axes_; }
  std::vector<std::string> axis_columns() const;  // results.csv columns of the varied values
  long size() const;                              // number of cells (trainings)
  SweepCell cell(long index) const;               // UserError if its config is invalid
  std::vector<std::string> labels(long index) const;  // cell(index).labels, without the config
  // Cell indices of shard i of n (1-based i): index % n == i - 1. Disjoint, and together all.
  std::vector<long> shard(int i, int n) const;

 private:
  std::string origin_, canonical_, fixed_toml_;
  std::string preset_;  // [sweep] preset: the layers under every cell's values ("" none)
  std::vector<SweepAxis> axes_;
};

// "i/n" as given to --shard; UserError unless 1 <= i <= n.
std::pair<int, int> parse_shard(const std::string& text);

}  // namespace nlinkrl

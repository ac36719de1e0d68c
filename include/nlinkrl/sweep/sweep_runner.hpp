// Running a sweep (DESIGN.md "Sweeps"): the cells of one shard, J trainings at a time in
// threads of this process (one LibTorch thread each), one results.csv row per finished
// training, cells already in results.csv skipped. Merging joins the outputs of shards.
#pragma once

#include <string>
#include <vector>

#include "nlinkrl/sweep/results_file.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"

namespace nlinkrl {

struct SweepOptions {
  int jobs = 1;
  int shard_i = 1, shard_n = 1;  // run cells with index % shard_n == shard_i - 1
  bool keep_checkpoints = false; // cells keep config.toml, progress.csv, summary.json, policy.pt
  bool quiet = false;            // no progress lines
};

struct SweepReport {
  long cells = 0;    // in this shard
  long skipped = 0;  // already in results.csv
  long ran = 0, failed = 0;
  long failed_internal = 0;  // of `failed`: not a UserError (nlinkrl's own fault)
  double wall_s = 0;
};

// results.csv columns: cell, the axis columns, seed (when not an axis), then the outcome.
std::vector<std::string> results_header(const SweepSpec& spec);

// The one rule a results.csv row of this spec is read by, when a sweep continues and when
// shards are merged: the cell inside the grid, its axis values the spec's for that cell, the
// seed and counters whole numbers >= 0, success true or false, wall_s a finite number >= 0,
// each passed count at most its tests.
ResultRowCheck results_row_check(const SweepSpec& spec);

// Runs (or continues) the sweep in `dir`; UserError when `dir` holds a different sweep.
SweepReport run_sweep(const SweepSpec& spec, const std::string& dir, const SweepOptions& options);

struct MergeReport {
  long cells = 0, present = 0, duplicates = 0;
  std::vector<long> missing;
};

// Joins the results.csv of shard directories (same spec.toml) into out/results.csv, under
// out's sweep lock. `out` must be new, empty or an earlier merge of the same spec (marked by
// out/merge.json); anything else is a UserError.
MergeReport merge_sweeps(const std::vector<std::string>& dirs, const std::string& out);

}  // namespace nlinkrl

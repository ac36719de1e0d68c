// nlinkrl sweep: a grid of trainings from a spec (DESIGN.md "Sweeps"), resumable and
// shardable for Slurm array jobs; `nlinkrl sweep merge` joins the shards' results.
#include <memory>
#include <thread>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/sweep/sweep_runner.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl::cli {
namespace {

struct SweepFlags {
  std::string spec, out, shard = "1/1";
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool keep_checkpoints = false, quiet = false, dry_run = false;
  std::vector<std::string> merge_dirs;
  std::string merge_out;
};

}  // namespace

void add_sweep(CLI::App& root, Runner& run) {
  auto f = std::make_shared<SweepFlags>();
  auto* app = root.add_subcommand(
      "sweep", "run a grid of trainings from SPEC.toml (paper 4); one results.csv row per training");
  app->add_option("spec", f->spec, "sweep specification (TOML: [sweep], [fixed.<section>], [[axis]])")
      ->check(CLI::ExistingFile);
  app->add_option("--out", f->out, "sweep directory: spec.toml, results.csv, cells/<index>/");
  app->add_option("--jobs,-j", f->jobs, "trainings at once, one thread each (default: number of cores)")
      ->capture_default_str();
  app->add_option("--shard", f->shard, "run only part i of n of the grid, e.g. 2/4 (Slurm array jobs)")
      ->capture_default_str();
  app->add_flag("--keep-checkpoints", f->keep_checkpoints, "keep each training's checkpoints/ (default: removed)");
  app->add_flag("--dry-run", f->dry_run, "check the spec and print the grid size, train nothing");
  app->add_flag("--quiet", f->quiet, "no progress lines");
  app->require_subcommand(0, 1);
  auto* merge = app->add_subcommand("merge", "join the results.csv of shard directories; report missing or duplicate cells");
  merge->add_option("dirs", f->merge_dirs, "sweep directories of the shards")->required()->check(CLI::ExistingDirectory);
  merge->add_option("--out", f->merge_out, "directory for the merged spec.toml and results.csv")->required();

  merge->callback([=, &run] {
    run = [=] {
      const auto r = merge_sweeps(f->merge_dirs, f->merge_out);
      fmt::print("merge: {} cells in the grid, {} present, {} missing, {} duplicate rows -> {}/results.csv\n",
                 r.cells, r.present, r.missing.size(), r.duplicates, f->merge_out);
      if (r.missing.empty() && r.duplicates == 0) return 0;
      std::vector<long> first(r.missing.begin(), r.missing.begin() + std::min<std::size_t>(10, r.missing.size()));
      fmt::print(stderr, "nlinkrl: error: merge incomplete: {} missing cell(s){}, {} duplicate row(s)\n",
                 r.missing.size(), first.empty() ? "" : fmt::format(" (first: {})", fmt::join(first, " ")),
                 r.duplicates);
      return 2;  // the shards' state, not nlinkrl's fault (docs/reliability.md, exit codes)
    };
  });
  app->callback([=, &run] {
    if (run) return;  // `sweep merge` already chose its runner
    run = [=] {
      if (f->spec.empty()) throw UserError("sweep needs a SPEC.toml (or: nlinkrl sweep merge DIR... --out DIR)");
      const auto spec = SweepSpec::from_file(f->spec);
      const auto [i, n] = parse_shard(f->shard);
      if (f->dry_run) {
        for (long c : spec.shard(i, n)) spec.cell(c);  // every config is checked
        fmt::print("sweep: {} cells ({} in shard {}/{}), every configuration valid\n", spec.size(),
                   spec.shard(i, n).size(), i, n);
        return 0;
      }
      if (f->out.empty()) throw UserError("sweep needs --out DIR");
      use_threads(1);
      SweepOptions o;
      o.jobs = f->jobs;
      o.shard_i = i;
      o.shard_n = n;
      o.keep_checkpoints = f->keep_checkpoints;
      o.quiet = f->quiet;
      const auto r = run_sweep(spec, f->out, o);
      fmt::print("sweep: done in {:.1f} s: {} trained, {} skipped (already done), {} failed -> {}/results.csv\n",
                 r.wall_s, r.ran, r.skipped, r.failed, f->out);
      if (r.failed > 0) {
        fmt::print(stderr, "nlinkrl: {}: {} cell(s) failed; re-run the same command to retry them\n",
                   r.failed_internal > 0 ? "internal error" : "error", r.failed);
        return r.failed_internal > 0 ? 1 : 2;
      }
      return 0;
    };
  });
}

}  // namespace nlinkrl::cli

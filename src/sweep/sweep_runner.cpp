#include "nlinkrl/sweep/sweep_runner.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlinkrl/train/attempts.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/sweep/results_file.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/dir_lock.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/parse.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {
namespace fs = std::filesystem;
namespace {

const std::vector<std::string> kOutcome = {"success",    "timesteps",     "wall_s",       "eval_passed",
                                           "eval_tests", "reeval_passed", "reeval_tests", "evaluations"};

bool seed_is_axis(const SweepSpec& spec) {
  for (const auto& a : spec.axes())
    if (a.key == "run.seed") return true;
  return false;
}

std::string duration(double s) {
  if (s < 120) return fmt::format("{:.0f} s", s);
  if (s < 7200) return fmt::format("{:.1f} min", s / 60);
  return fmt::format("{:.1f} h", s / 3600);
}

std::vector<std::string> row_of(const SweepCell& cell, bool seed_axis, const TrainSummary& s) {
  std::vector<std::string> row = {std::to_string(cell.index)};
  row.insert(row.end(), cell.labels.begin(), cell.labels.end());
  if (!seed_axis) row.push_back(std::to_string(cell.config.seed));
  row.push_back(s.success ? "true" : "false");
  row.push_back(std::to_string(s.timesteps));
  row.push_back(fmt::format("{:.3f}", s.wall_s));
  row.push_back(std::to_string(s.eval_passed));
  row.push_back(std::to_string(s.eval_tests));
  row.push_back(std::to_string(s.reeval_passed()));
  row.push_back(std::to_string(s.reeval_tests()));
  row.push_back(std::to_string(s.evaluations));
  return row;
}

// The spec a directory was started with; a different one there is an error, never a mix.
void claim_directory(const SweepSpec& spec, const std::string& dir, const SweepOptions& o) {
  std::error_code ec;
  fs::create_directories(dir + "/cells", ec);
  if (ec) throw UserError(fmt::format("cannot create sweep directory '{}': {}", dir, ec.message()));
  const std::string spec_file = dir + "/spec.toml", shard_file = dir + "/shard.json";
  const nlohmann::json shard = {{"shard", o.shard_i}, {"of", o.shard_n}, {"cells_total", spec.size()}};
  if (fs::exists(spec_file)) {
    if (read_file(spec_file) != spec.canonical())
      throw UserError(fmt::format("'{}' holds another sweep (its spec.toml differs); use a new --out", dir));
    if (fs::exists(shard_file)) {
      const auto found = nlohmann::json::parse(read_file(shard_file), nullptr, false);
      if (found != shard)
        throw UserError(fmt::format("'{}' holds another shard of this sweep ({}), not {}/{}", dir,
                                    found.is_discarded() ? "unreadable shard.json" : found.dump(), o.shard_i, o.shard_n));
    }
  }
  write_file_atomic(spec_file, spec.canonical());
  write_file_atomic(shard_file, shard.dump(2) + "\n");
}

// What a merge leaves in its folder; merge.json marks it as one.
constexpr const char* kMergeMarker = "merge.json";

bool merge_file_name(const std::string& name) {
  for (const char* keep : {".lock", "spec.toml", "results.csv", kMergeMarker}) {
    const std::string k = keep;
    if (name == k) return true;
    // a temporary of an interrupted merge: NAME.tmp.PID
    const std::string tmp = k + ".tmp.";
    if (name.rfind(tmp, 0) == 0 && name.size() > tmp.size() &&
        name.find_first_not_of("0123456789", tmp.size()) == std::string::npos)
      return true;
  }
  return false;
}

// A merge writes only into a new or empty folder, or over an earlier merge of the same spec:
// never into a shard or a sweep (their cells/ would sit beside another spec's results).
void check_merge_target(const std::string& out, const std::string& spec_text) {
  std::error_code ec;
  const auto st = fs::symlink_status(out, ec);
  if (ec || !fs::exists(st)) return;
  if (!fs::is_directory(fs::status(out, ec)))
    throw UserError(fmt::format("--out '{}' exists and is not a folder", out));
  bool marked = false;
  for (const auto& e : fs::directory_iterator(out, ec)) {
    const std::string name = e.path().filename().string();
    if (!merge_file_name(name))
      throw UserError(fmt::format("--out '{}' is not empty and not an earlier merge (it holds '{}'); merge into a new or "
                                  "empty folder",
                                  out, name));
    marked |= name == kMergeMarker;
  }
  if (ec) throw UserError(fmt::format("cannot list '{}': {}", out, ec.message()));
  const bool has_spec = fs::exists(out + "/spec.toml");
  if (has_spec && !marked)
    throw UserError(fmt::format("--out '{}' holds a sweep, not an earlier merge; merge into a new or empty folder", out));
  if (has_spec && read_file(out + "/spec.toml") != spec_text)
    throw UserError(fmt::format("--out '{}' holds the merge of another sweep (its spec.toml differs); use a new --out", out));
}

}  // namespace

std::vector<std::string> results_header(const SweepSpec& spec) {
  std::vector<std::string> h = {"cell"};
  for (const auto& c : spec.axis_columns()) h.push_back(c);
  if (!seed_is_axis(spec)) h.push_back("seed");
  h.insert(h.end(), kOutcome.begin(), kOutcome.end());
  return h;
}

namespace {

bool results_whole_number(const std::string& v, unsigned long long max) {
  if (v.empty() || v.size() > 20 || v.find_first_not_of("0123456789") != std::string::npos) return false;
  errno = 0;
  const unsigned long long n = std::strtoull(v.c_str(), nullptr, 10);
  return errno == 0 && n <= max;
}

}  // namespace

ResultRowCheck results_row_check(const SweepSpec& spec) {
  const std::vector<std::string> header = results_header(spec);
  const std::size_t n_axis = spec.axis_columns().size();
  const long size = spec.size();
  return [header, n_axis, size, &spec](const std::vector<std::string>& f) -> std::string {
    if (f.size() != header.size()) return fmt::format("{} values where the header has {}", f.size(), header.size());
    const long cell = std::strtol(f[0].c_str(), nullptr, 10);
    if (!results_whole_number(f[0], static_cast<unsigned long long>(size) - 1))
      return fmt::format("cell '{}' is not a cell of this sweep (0..{})", excerpt(f[0]), size - 1);
    const auto labels = spec.labels(cell);
    for (std::size_t c = 0; c < n_axis; ++c)
      if (f[1 + c] != labels[c])
        return fmt::format("{} = '{}' is not cell {}'s value '{}'", header[1 + c], excerpt(f[1 + c]), cell, labels[c]);
    constexpr auto kInt = static_cast<unsigned long long>(std::numeric_limits<int>::max());
    constexpr auto kLong = static_cast<unsigned long long>(std::numeric_limits<long>::max());
    for (std::size_t c = 1 + n_axis; c < header.size(); ++c) {
      const std::string& name = header[c];
      const std::string& v = f[c];
      bool ok = true;
      if (name == "seed") ok = results_whole_number(v, std::numeric_limits<std::uint64_t>::max());
      else if (name == "success") ok = v == "true" || v == "false";
      else if (name == "timesteps") ok = results_whole_number(v, kLong);
      else if (name == "wall_s") {
        char* stop = nullptr;
        const double w = v.empty() ? -1 : std::strtod(v.c_str(), &stop);
        ok = !v.empty() && *stop == '\0' && std::isfinite(w) && w >= 0;
      } else ok = results_whole_number(v, kInt);  // the pass and test counts, evaluations
      if (!ok) return fmt::format("{} = '{}' is not {}", name, excerpt(v),
                                  name == "success" ? "true or false"
                                  : name == "wall_s" ? "a finite number >= 0" : "a whole number >= 0");
    }
    for (const char* which : {"eval", "reeval"}) {
      const auto at = [&](const std::string& col) {
        return std::stoull(f[std::find(header.begin(), header.end(), col) - header.begin()]);
      };
      if (at(fmt::format("{}_passed", which)) > at(fmt::format("{}_tests", which)))
        return fmt::format("{}_passed is more than {}_tests", which, which);
    }
    return "";
  };
}

SweepReport run_sweep(const SweepSpec& spec, const std::string& dir, const SweepOptions& o) {
  if (o.jobs < 1 || o.jobs > 256) throw UserError(fmt::format("--jobs must be in 1..256, got {}", o.jobs));
  const auto t0 = std::chrono::steady_clock::now();
  const auto indices = spec.shard(o.shard_i, o.shard_n);
  std::vector<SweepCell> cells;  // every config checked before the first training starts
  cells.reserve(indices.size());
  for (long i : indices) cells.push_back(spec.cell(i));

  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw UserError(fmt::format("cannot create sweep directory '{}': {}", dir, ec.message()));
  const DirectoryLock lock(dir, "sweep");  // before anything in it is read or removed
  claim_directory(spec, dir, o);
  ResultsFile results(dir + "/results.csv", join_csv(results_header(spec)), results_row_check(spec));
  std::set<long> done;
  for (const auto& r : results.rows()) done.insert(r.cell);
  std::vector<const SweepCell*> pending;
  for (const auto& c : cells)
    if (!done.count(c.index)) pending.push_back(&c);

  SweepReport report;
  report.cells = static_cast<long>(cells.size());
  report.skipped = report.cells - static_cast<long>(pending.size());
  const bool seed_axis = seed_is_axis(spec);
  const auto columns = spec.axis_columns();
  if (!o.quiet) {
    fmt::print("sweep: {} cells in {}{}, {} already done, {} to run with {} job(s)\n", report.cells, dir,
               o.shard_n > 1 ? fmt::format(" (shard {}/{} of {})", o.shard_i, o.shard_n, spec.size()) : "",
               report.skipped, pending.size(), o.jobs);
    if (results.repaired() > 0) fmt::print("sweep: dropped {} torn line(s) from results.csv\n", results.repaired());
    std::fflush(stdout);
  }

  std::atomic<std::size_t> next{0};
  std::atomic<long> internal{0};
  std::mutex print;
  long finished = 0;
  auto worker = [&] {
    for (std::size_t k = next++; k < pending.size(); k = next++) {
      const SweepCell& cell = *pending[k];
      const std::string run_dir = fmt::format("{}/cells/{}", dir, cell.index);
      std::string outcome;
      bool ok = true;
      try {
        fs::remove_all(run_dir);  // a cell interrupted before its row was written starts over
        TrainOptions topt;
        topt.quiet = true;
        const auto summary = train(cell.config, run_dir, false, topt);
        results.append(row_of(cell, seed_axis, summary));
        if (!o.keep_checkpoints) {
          fs::remove_all(run_dir + "/checkpoints");
          for (int a = 1; fs::exists(attempt_dir(run_dir, a)); ++a) fs::remove_all(attempt_dir(run_dir, a) + "/checkpoints");
        }
        outcome = summary.success ? fmt::format("success at {} steps", summary.timesteps)
                                  : fmt::format("no success in {} steps", summary.timesteps);
        outcome += fmt::format(", {:.1f} s", summary.wall_s);
      } catch (const std::exception& e) {
        ok = false;
        // A UserError (a full disk, a diverged training) or a file system's refusal is the
        // cell's input or machine; any other exception is nlinkrl's own fault, which the exit
        // code keeps apart.
        if (dynamic_cast<const UserError*>(&e) == nullptr && dynamic_cast<const fs::filesystem_error*>(&e) == nullptr)
          ++internal;
        std::string what = e.what();
        outcome = "FAILED: " + what.substr(0, what.find('\n'));
      }
      std::lock_guard<std::mutex> lock(print);
      ++finished;
      if (!ok) ++report.failed;
      if (o.quiet && ok) continue;
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double eta = elapsed / finished * static_cast<double>(pending.size() - finished);
      std::vector<std::string> what;
      for (std::size_t c = 0; c < columns.size(); ++c) what.push_back(columns[c] + "=" + cell.labels[c]);
      fmt::print("sweep: {}/{} | cell {} [{}] {} | elapsed {}, ETA {}\n", report.skipped + finished,
                 report.cells, cell.index, fmt::join(what, " "), outcome, duration(elapsed), duration(eta));
      std::fflush(stdout);
    }
  };
  std::vector<std::thread> threads;
  const int n_threads = std::min<int>(o.jobs, std::max<int>(1, static_cast<int>(pending.size())));
  for (int j = 0; j < n_threads; ++j) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  report.ran = finished - report.failed;
  report.failed_internal = internal;
  report.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

MergeReport merge_sweeps(const std::vector<std::string>& dirs, const std::string& out) {
  if (dirs.empty()) throw UserError("merge needs at least one sweep directory");
  for (const auto& d : dirs) {
    std::error_code ec;
    if (fs::equivalent(d, out, ec))
      throw UserError(fmt::format("--out '{}' is one of the input folders; merge into a new folder", out));
  }
  std::string spec_text;
  for (const auto& d : dirs) {
    const std::string file = d + "/spec.toml";
    if (!fs::exists(file)) throw UserError(fmt::format("'{}' is not a sweep directory (no spec.toml)", d));
    const std::string text = read_file(file);
    if (spec_text.empty()) spec_text = text;
    else if (text != spec_text) throw UserError(fmt::format("'{}' holds another sweep than '{}'", d, dirs[0]));
  }
  const SweepSpec spec = SweepSpec::from_string(spec_text, dirs[0] + "/spec.toml");
  const std::string header = join_csv(results_header(spec));
  std::map<long, std::vector<std::string>> rows;
  MergeReport report;
  report.cells = spec.size();
  for (const auto& d : dirs) {
    const std::string file = d + "/results.csv";
    if (!fs::exists(file)) continue;  // a shard that never started: its cells are missing
    int torn = 0;  // a shard killed mid-write: its last line's cell is missing, as if never run
    for (auto& r : read_results(file, header, results_row_check(spec), &torn))
      if (!rows.emplace(r.cell, std::move(r.fields)).second) ++report.duplicates;
  }
  for (long c = 0; c < spec.size(); ++c)
    if (!rows.count(c)) report.missing.push_back(c);
  report.present = static_cast<long>(rows.size());
  // A folder without a .lock is checked before the lock is taken, so that a foreign folder
  // does not even get one; every folder is checked under it (a sweep may start in between).
  std::error_code ec;
  if (!fs::exists(out + "/.lock", ec)) check_merge_target(out, spec_text);
  fs::create_directories(out, ec);
  if (ec) throw UserError(fmt::format("cannot create '{}': {}", out, ec.message()));
  const DirectoryLock lock(out, "sweep");  // a running sweep (or merge) there holds it
  check_merge_target(out, spec_text);
  std::string text = header + "\n";
  for (const auto& [c, f] : rows) text += join_csv(f) + "\n";
  // The marker first: a merge interrupted after it can be repeated into the same folder.
  nlohmann::json marker = {{"merged_from", dirs}, {"cells_total", spec.size()}};
  write_file_atomic(out + "/" + kMergeMarker, marker.dump(2) + "\n");
  write_file_atomic(out + "/spec.toml", spec_text);
  write_file_atomic(out + "/results.csv", text);
  return report;
}

}  // namespace nlinkrl

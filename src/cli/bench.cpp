#include "bench.hpp"

#include <regex.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <regex>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_dense.hpp"

namespace nlinkrl::cli {
namespace {

std::map<std::string, nlohmann::json>& bench_fields() {
  static std::map<std::string, nlohmann::json> fields;
  return fields;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Collects every repetition, then prints per benchmark the median of each counter.
class JsonLinesReporter : public benchmark::BenchmarkReporter {
 public:
  explicit JsonLinesReporter(bool json) : json_(json) {}
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& run : runs) {
      if (run.run_type != Run::RT_Iteration) continue;
      std::string name = run.run_name.str();
      const std::string suffix = "/real_time";  // added by UseRealTime()
      if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
        name.resize(name.size() - suffix.size());
      if (run.error_occurred) {
        fmt::print(stderr, "nlinkrl bench: {} failed: {}\n", name, run.error_message);
        continue;
      }
      auto& acc = results_[name];
      if (acc.order < 0) acc.order = static_cast<int>(results_.size());
      acc.time_s.push_back(run.GetAdjustedRealTime() / 1e9);  // time unit is ns
      for (const auto& [key, counter] : run.counters) acc.counters[key].push_back(counter.value);
      if (run.repetition_index + 1 >= run.repetitions) print(name, acc);
    }
  }

 private:
  struct Accumulated {
    int order = -1;
    std::vector<double> time_s;
    std::map<std::string, std::vector<double>> counters;
  };

  void print(const std::string& name, const Accumulated& acc) {
    nlohmann::json j = bench_fields()[name];
    for (const auto& [key, values] : acc.counters) j[key] = median(values);
    j["s_per_iteration"] = median(acc.time_s);
    j["repetitions"] = acc.time_s.size();
    j["kernels"] = fixed::kernels_name(fixed::kernels());  // the dense layers' width (util/fixed_dense)
    if (json_) {
      fmt::print("{}\n", j.dump());
    } else {
      fmt::print("{:<40}", name);
      for (const auto& [key, values] : acc.counters) fmt::print("  {} = {:.4g}", key, median(values));
      fmt::print("  (median of {})\n", acc.time_s.size());
    }
    std::fflush(stdout);
  }

  bool json_;
  std::map<std::string, Accumulated> results_;
};

struct BenchOptions {
  bool json = false;
  int repetitions = 5;
  double min_time = 0.2;
  std::string filter = ".";
};

int run_bench(const std::string& part, const BenchOptions& o) {
  if (o.repetitions < 1) throw UserError(fmt::format("--repetitions must be >= 1, got {}", o.repetitions));
  if (!(o.min_time > 0)) throw UserError(fmt::format("--min-time must be > 0, got {}", o.min_time));
  // Checked here: Google Benchmark would print its own line for a bad regex, then ours.
  regex_t re;
  if (::regcomp(&re, o.filter.c_str(), REG_EXTENDED | REG_NOSUB) != 0)
    throw UserError(fmt::format("--filter '{}' is not a valid regular expression", o.filter));
  ::regfree(&re);
  try {
    std::regex check(o.filter, std::regex::extended);
  } catch (const std::regex_error&) {
    throw UserError(fmt::format("--filter '{}' is not a valid regular expression", o.filter));
  }
  if (part == "env") register_env_benchmarks();
  if (part == "ppo") register_ppo_benchmarks();
  std::vector<std::string> args{"nlinkrl-bench", fmt::format("--benchmark_repetitions={}", o.repetitions),
                                fmt::format("--benchmark_min_time={}", o.min_time),
                                fmt::format("--benchmark_filter={}", o.filter),
                                // Repetitions of all benchmarks in random order, so a slow spell
                                // of this shared machine spreads over all of them (ratios hold).
                                "--benchmark_enable_random_interleaving=true"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  int argc = static_cast<int>(argv.size());
  benchmark::Initialize(&argc, argv.data());
  JsonLinesReporter reporter(o.json);
  if (!o.json)
    fmt::print("kernels: {} (NLINKRL_KERNELS=sse2, avx2 or avx512 chooses)\n", fixed::kernels_name(fixed::kernels()));
  const size_t ran = benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  if (ran == 0) throw UserError(fmt::format("no benchmark matches --filter '{}'", o.filter));
  return 0;
}

}  // namespace

void register_bench(const std::string& name, nlohmann::json fields,
                    std::function<void(benchmark::State&)> fn) {
  bench_fields()[name] = std::move(fields);
  benchmark::RegisterBenchmark(name.c_str(), [fn](benchmark::State& st) { fn(st); })
      ->Unit(benchmark::kNanosecond)
      ->UseRealTime();
}

void add_bench(CLI::App& root, Runner& run) {
  auto o = std::make_shared<BenchOptions>();
  auto* app = root.add_subcommand("bench", "speed benchmarks (Google Benchmark), medians over repetitions");
  app->require_subcommand(1);
  for (const auto& [part, what] : std::vector<std::pair<std::string, std::string>>{
           {"env", "environment copy-steps per second, and MuJoCo's on the same model"},
           {"ppo", "rollout steps/s, PPO minibatch update time, evaluation time, curriculum cost"}}) {
    auto* sub = app->add_subcommand(part, what);
    sub->add_flag("--json", o->json, "one JSON object per line");
    sub->add_option("--repetitions", o->repetitions, "repetitions per benchmark (median reported)")
        ->capture_default_str();
    sub->add_option("--min-time", o->min_time, "minimum seconds per repetition")->capture_default_str();
    sub->add_option("--filter", o->filter, "regex over benchmark names")->capture_default_str();
    sub->callback([o, part = part, &run] { run = [o, part] { return run_bench(part, *o); }; });
  }
}

}  // namespace nlinkrl::cli

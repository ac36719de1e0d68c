// `nlinkrl bench <part>`: Google Benchmark runs, reported as one JSON object per line
// (medians over repetitions) so figures can be collected by scripts and put in the README.
#pragma once

#include <functional>
#include <string>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

namespace nlinkrl::cli {

// Registers one benchmark; `fields` (links, copies, ...) are printed with its result, and
// every user counter set on the state (e.g. steps_per_s as a rate) becomes a JSON field.
void register_bench(const std::string& name, nlohmann::json fields,
                    std::function<void(benchmark::State&)> fn);

// The parts, each registering its benchmarks (bench_<part>.cpp).
void register_env_benchmarks();
void register_ppo_benchmarks();  // ppo, evaluation and curriculum figures

}  // namespace nlinkrl::cli

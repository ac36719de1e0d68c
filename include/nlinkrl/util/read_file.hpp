// Reading a whole file for parsing (specs, results, metadata written by nlinkrl). Inputs must
// be regular files within a stated size (docs/reliability.md): a FIFO without a writer would
// block forever, /dev/zero would never end.
#pragma once

#include <cstdint>
#include <string>

namespace nlinkrl {

// Text inputs: configs, sweep specs, results.csv, resume states, --force-csv, zone.csv.
constexpr std::uint64_t kMaxTextInput = std::uint64_t{256} << 20;
// Policy files (eight hidden layers of 4096, the largest network, are ~0.5 GB).
constexpr std::uint64_t kMaxPolicyInput = std::uint64_t{2} << 30;

// Why `path` is no input (see below), "" when it is one.
std::string input_problem(const std::string& path, std::uint64_t max_bytes = kMaxTextInput);
// UserError "cannot read '<path>': <why>" unless `path` (after symlinks) is a regular file of
// at most `max_bytes`; never opens it, so a FIFO cannot block.
void require_regular_input(const std::string& path, std::uint64_t max_bytes = kMaxTextInput);

// The file's bytes, after require_regular_input; UserError "cannot read '<path>'" otherwise.
std::string read_file(const std::string& path, std::uint64_t max_bytes = kMaxTextInput);

}  // namespace nlinkrl

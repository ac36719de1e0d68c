// `simulate --force-csv FILE`: read_number_lines takes a path, so each input is written to a
// per-process file first. Every number it returns must be finite (simulate integrates them).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include <unistd.h>

#include "fuzz_target.hpp"
#include "nlinkrl/util/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/nlinkrl-fuzz-force-" + std::to_string(::getpid()) + ".csv";
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data),
                                                                static_cast<std::streamsize>(size));
  nlinkrl::fuzz::expect_only_user_errors([&] {
    for (const double f : nlinkrl::read_number_lines(path, "--force-csv"))
      nlinkrl::fuzz::require(std::isfinite(f), "forces are finite");
  });
  return 0;
}

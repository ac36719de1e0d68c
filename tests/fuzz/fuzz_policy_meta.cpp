// The meta.json of a policy file as load_policy reads it (parse_policy_meta: JSON, format,
// version, model, task, test_error), without the TorchScript zip around it.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_target.hpp"
#include "nlinkrl/io/policy_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlinkrl::fuzz::expect_only_user_errors([&] { nlinkrl::parse_policy_meta(text, "fuzz.pt"); });
  return 0;
}

// A whole policy file as the native reader takes it (io/native_policy: the zip archive, the
// pickle of data.pkl, the tensor records, meta.json, the code check), without LibTorch.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_target.hpp"
#include "nlinkrl/io/native_policy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  nlinkrl::fuzz::expect_only_user_errors([&] { nlinkrl::read_native_policy(std::move(bytes), "fuzz.pt"); });
  return 0;
}

// `train --config FILE.toml` / config.toml of a run: TrainConfig::from_toml_string. A config it
// accepts must write (to_toml) a text that reads back to the same config.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_target.hpp"
#include "nlinkrl/config/train_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlinkrl::fuzz::expect_only_user_errors([&] {
    const auto c = nlinkrl::TrainConfig::from_toml_string(text, "fuzz.toml");
    const std::string written = c.to_toml();
    const auto again = nlinkrl::TrainConfig::from_toml_string(written, "fuzz.toml (written)");
    nlinkrl::fuzz::require(again.to_toml() == written, "config -> to_toml -> config round trip");
  });
  return 0;
}

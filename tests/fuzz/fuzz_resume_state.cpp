// checkpoints/resume_<t>.json as CheckpointManager::latest reads it (read_resume_state). A state
// it accepts must survive to_json -> from_json unchanged.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_target.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlinkrl::fuzz::expect_only_user_errors([&] {
    const auto s = nlinkrl::read_resume_state(text, "resume.json");
    const auto j = s.to_json();
    nlinkrl::fuzz::require(nlinkrl::ResumeState::from_json(j).to_json() == j, "resume state round trip");
  });
  return 0;
}

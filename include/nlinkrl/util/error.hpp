// One error type for everything a user can get wrong (bad config, bad file, bad value).
// The CLI prints what() on one line and exits with code 2; nothing else catches it.
#pragma once

#include <stdexcept>
#include <string>

namespace nlinkrl {

class UserError : public std::runtime_error {
 public:
  explicit UserError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace nlinkrl

// Reading a whole file for parsing (specs, results, metadata written by nlinkrl).
#pragma once

#include <string>

namespace nlinkrl {

// The file's bytes; UserError "cannot read '<path>'" when it cannot be opened.
std::string read_file(const std::string& path);

}  // namespace nlinkrl

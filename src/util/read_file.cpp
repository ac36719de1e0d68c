#include "nlinkrl/util/read_file.hpp"

#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UserError(fmt::format("cannot read '{}'", path));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace nlinkrl

#include "nlinkrl/util/atomic_file.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

std::string temporary_path_for(const std::string& path) {
  return fmt::format("{}.tmp.{}", path, static_cast<long>(::getpid()));
}

void rename_over(const std::string& from, const std::string& to) {
  if (std::rename(from.c_str(), to.c_str()) != 0) {
    std::remove(from.c_str());
    throw UserError(fmt::format("cannot rename '{}' to '{}'", from, to));
  }
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& fill) {
  const std::string tmp = temporary_path_for(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw UserError(fmt::format("cannot write '{}'", path));
    fill(out);
    out.flush();
    if (!out) {
      out.close();
      std::remove(tmp.c_str());
      throw UserError(fmt::format("error while writing '{}'", path));
    }
  }
  rename_over(tmp, path);
}

void write_file_atomic(const std::string& path, const std::string& content) {
  write_file_atomic(path, [&](std::ostream& out) { out << content; });
}

}  // namespace nlinkrl

#include "nlinkrl/util/parse.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/read_file.hpp"

namespace nlinkrl {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

}  // namespace

std::string excerpt(const std::string& value, std::size_t max_bytes) {
  if (value.size() <= max_bytes) return value;
  return fmt::format("{}... ({} bytes)", value.substr(0, max_bytes), value.size());
}

double parse_double(const std::string& token, const std::string& what) {
  const std::string t = trim(token);
  if (t.empty()) throw UserError(fmt::format("{}: empty value", what));
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || errno == ERANGE || !std::isfinite(v))
    throw UserError(fmt::format("{}: '{}' is not a finite number", what, excerpt(t)));
  return v;
}

std::vector<double> parse_double_list(const std::string& text, const std::string& what) {
  std::vector<double> out;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    out.push_back(parse_double(text.substr(start, comma - start), what));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

std::vector<double> read_number_lines(const std::string& path, const std::string& what) {
  std::istringstream in;
  try {
    in.str(read_file(path));
  } catch (const UserError& e) {
    throw UserError(fmt::format("{}: {}", what, e.what()));
  }
  std::vector<double> out;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    out.push_back(parse_double(t, fmt::format("{} '{}' line {}", what, path, number)));
  }
  if (in.bad()) throw UserError(fmt::format("{}: error reading '{}'", what, path));
  return out;
}

}  // namespace nlinkrl

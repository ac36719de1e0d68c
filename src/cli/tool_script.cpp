// The Python scripts the commands hand their drawing to (tools/plot_zone.py, tools/animate.py).
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "commands.hpp"

namespace nlinkrl::cli {
namespace fs = std::filesystem;

std::string find_tool_script(const std::string& given, const char* env_var, const char* name) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv(env_var)) return env;
  // The source tree this binary was built from, then beside the binary (build/ or an install).
  std::vector<fs::path> candidates{fs::path(__FILE__).parent_path() / ".." / ".." / "tools" / name};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "tools" / name);
    candidates.push_back(exe.parent_path() / "tools" / name);
  }
  for (const auto& c : candidates)
    if (fs::exists(c, ec)) return fs::weakly_canonical(c, ec).string();
  return "";
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace nlinkrl::cli

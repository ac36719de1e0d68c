// `train --preset NAME`: presets/NAME.toml, found like the tool scripts (tool_script.cpp).
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/build_info.hpp"
#include "commands.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl::cli {
namespace fs = std::filesystem;

namespace {

// $NLINKRL_PRESETS, else beside the binary (an install's share/nlinkrl/presets), else the
// source tree CMake configured this build from; "" when there is none.
fs::path presets_dir() {
  if (const char* env = std::getenv("NLINKRL_PRESETS")) return env;
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "share" / "nlinkrl" / "presets");
    candidates.push_back(exe.parent_path() / "presets");
  }
  candidates.push_back(NLINKRL_PRESETS_DIR);
  for (const auto& c : candidates)
    if (fs::is_directory(c, ec)) return fs::weakly_canonical(c, ec);
  return {};
}

}  // namespace

std::string find_preset(const std::string& name) {
  const fs::path dir = presets_dir();
  if (dir.empty())
    throw UserError(fmt::format("--preset {}: no presets folder found (beside the source tree or the binary; "
                                "set NLINKRL_PRESETS to one)", name));
  // A name, not a path: --config takes files.
  const bool plain = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
  const fs::path file = dir / (name + ".toml");
  std::error_code ec;
  if (plain && fs::is_regular_file(file, ec)) return file.string();
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".toml") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  throw UserError(fmt::format("unknown preset '{}' (in {}: {})", name, dir.string(), list.empty() ? "none" : list));
}

}  // namespace nlinkrl::cli

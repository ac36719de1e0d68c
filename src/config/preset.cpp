// Presets: presets/NAME.toml, found like the tool scripts (cli/tool_script.cpp), and their layers.
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/config/preset.hpp"

#include "nlinkrl/build_info.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/toml_integer.hpp"

namespace nlinkrl {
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

namespace {

toml::table parse_preset(const std::string& path) {
  try {
    return toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw UserError(fmt::format("{}:{}:{}: {}", path, e.source().begin.line, e.source().begin.column,
                                std::string(e.description())));
  }
}

void add_layers(const std::string& name, int links, int depth, std::vector<ConfigLayer>& out) {
  if (depth > 8) throw UserError(fmt::format("preset '{}': more than 8 bases (a cycle of base = ...?)", name));
  const std::string path = find_preset(name);
  toml::table t = parse_preset(path);
  if (const auto* base = t.get("base")) {
    if (!base->is_string()) throw UserError(fmt::format("{}: base must be the name of a preset", path));
    add_layers(*base->value<std::string>(), links, depth + 1, out);
    t.erase("base");
  }
  toml::table per_n;
  if (const auto* l = t.get("links")) {
    if (!l->is_table()) throw UserError(fmt::format("{}: 'links' must be tables [links.N.<section>]", path));
    per_n = *l->as_table();
    t.erase("links");
  }
  out.push_back({std::move(t), path});
  if (per_n.empty()) return;
  std::string have;
  for (const auto& [n, sub] : per_n) {
    if (!sub.is_table()) throw UserError(fmt::format("{}: [links.{}] must be a table of sections", path, n.str()));
    have += (have.empty() ? "" : ", ") + std::string(n.str());
  }
  const auto* mine = per_n.get(std::to_string(links));
  if (mine == nullptr)
    throw UserError(fmt::format("preset '{}' has values for {} links, not for {} (--links)", name, have, links));
  out.push_back({*mine->as_table(), fmt::format("{} [links.{}]", path, links)});
}

}  // namespace

std::vector<ConfigLayer> preset_layers(const std::string& name, int links) {
  std::vector<ConfigLayer> out;
  add_layers(name, links, 0, out);
  return out;
}

}  // namespace nlinkrl

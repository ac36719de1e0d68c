// Per-process scratch directories for the tests: <tmp>/nlinkrl-<group>-<name>-<pid>, emptied
// first (the pid keeps parallel ctest processes apart). `create` makes the directory itself;
// without it only the parent exists, for code that must create its run directory on its own.
#pragma once

#include <filesystem>
#include <string>

#include <unistd.h>

namespace nlinkrl::test {

inline std::string fresh_dir(const std::string& group, const std::string& name, bool create) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("nlinkrl-" + group + "-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  if (create) std::filesystem::create_directories(dir);
  return dir.string();
}

}  // namespace nlinkrl::test

// The Python scripts the commands hand their drawing to (tools/plot_zone.py, tools/animate.py),
// found through the layout recorded at configure time and run without a shell.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/build_info.hpp"
#include "commands.hpp"
#include "nlinkrl/util/error.hpp"

extern char** environ;

namespace nlinkrl::cli {
namespace fs = std::filesystem;

std::string find_tool_script(const std::string& given, const char* env_var, const char* name) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv(env_var)) return env;
  // Beside the binary first (an install's share/nlinkrl/tools, a build folder's ../tools),
  // then the source tree CMake configured this build from.
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "share" / "nlinkrl" / "tools" / name);
    candidates.push_back(exe.parent_path() / "tools" / name);
  }
  candidates.push_back(fs::path(NLINKRL_TOOLS_DIR) / name);
  for (const auto& c : candidates)
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec).string();
  return "";
}

ScriptResult run_python_script(const std::string& script, const std::vector<std::string>& args) {
  const std::string python = "/usr/bin/python3";  // Debian's, which has python3-matplotlib
  if (access(python.c_str(), X_OK) != 0)
    throw UserError(fmt::format("{} needs {} (apt-get install python3)", fs::path(script).filename().string(), python));
  std::vector<std::string> argv_s{python, script};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);

  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) throw UserError(fmt::format("cannot start {}: {}", python, std::strerror(errno)));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);  // both streams: the
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);  // error is its last line
  pid_t pid = 0;
  const int err = posix_spawn(&pid, python.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  if (err != 0) {
    close(fds[0]);
    throw UserError(fmt::format("cannot start {}: {}", python, std::strerror(err)));
  }
  ScriptResult r;
  char buf[4096];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) != 0;) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    r.output.append(buf, static_cast<size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return r;
}

std::string ScriptResult::error_line(const std::string& script) const {
  std::string out = output;
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  const auto nl = out.rfind('\n');
  std::string last = out.substr(nl == std::string::npos ? 0 : nl + 1);
  const std::string name = fs::path(script).filename().string();
  const std::string prefix = name + ": error: ";
  if (last.rfind(prefix, 0) == 0) last = last.substr(prefix.size());
  return last.empty() ? fmt::format("{} failed (exit {})", name, exit_code) : fmt::format("{}: {}", name, last);
}

}  // namespace nlinkrl::cli

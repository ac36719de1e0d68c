// The Python scripts the commands hand their drawing to (tools/plot_zone.py, tools/animate.py),
// found through the layout recorded at configure time and run without a shell.
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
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

namespace {

// What the signal handler needs while a script runs: the child's process group and the
// temporaries to remove, set up before the handler is installed and not changed while it is.
volatile pid_t g_child = 0;
const std::vector<std::string>* g_temporaries = nullptr;
constexpr int kForwarded[] = {SIGINT, SIGTERM, SIGHUP};

// Killed while the script draws: the script (and what it started, e.g. ffmpeg) goes first,
// then the temporaries it was reading or writing, then this process, by the same signal.
// Only async-signal-safe calls.
void on_fatal_signal(int sig) {
  const pid_t child = g_child;
  if (child > 0) {
    ::kill(-child, SIGKILL);
    ::waitpid(child, nullptr, 0);
  }
  if (g_temporaries != nullptr)
    for (const auto& t : *g_temporaries) ::unlink(t.c_str());
  ::signal(sig, SIG_DFL);
  ::raise(sig);  // delivered when the handler returns (the signal is blocked inside it)
}

}  // namespace

ScriptResult run_python_script(const std::string& script, const std::vector<std::string>& args,
                               const std::vector<std::string>& temporaries) {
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
  // The forwarded signals stay blocked until the handler knows the child, so none can come
  // between the fork and that.
  sigset_t fatal, old_mask;
  sigemptyset(&fatal);
  for (int sig : kForwarded) sigaddset(&fatal, sig);
  pthread_sigmask(SIG_BLOCK, &fatal, &old_mask);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // The child: only async-signal-safe calls until exec (the parent has other threads).
    // Its own process group, so that a kill reaches what it starts too; SIGKILL when the
    // parent dies, even by SIGKILL (which no handler sees).
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
    for (int sig : kForwarded) ::signal(sig, SIG_DFL);
    pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
    const int null = ::open("/dev/null", O_RDONLY);
    if (null >= 0) ::dup2(null, STDIN_FILENO);
    ::dup2(fds[1], STDOUT_FILENO);  // both streams: the error is its last line
    ::dup2(fds[1], STDERR_FILENO);
    ::execve(python.c_str(), argv.data(), environ);
    ::_exit(127);
  }
  const int fork_errno = errno;
  close(fds[1]);
  if (pid < 0) {
    pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
    close(fds[0]);
    throw UserError(fmt::format("cannot start {}: {}", python, std::strerror(fork_errno)));
  }
  ::setpgid(pid, pid);  // as the child does: whichever runs first
  g_temporaries = &temporaries;
  g_child = pid;
  struct sigaction handler {}, old_actions[std::size(kForwarded)];
  handler.sa_handler = on_fatal_signal;
  sigemptyset(&handler.sa_mask);
  for (int sig : kForwarded) sigaddset(&handler.sa_mask, sig);
  for (std::size_t k = 0; k < std::size(kForwarded); ++k) sigaction(kForwarded[k], &handler, &old_actions[k]);
  pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);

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
  pthread_sigmask(SIG_BLOCK, &fatal, nullptr);
  for (std::size_t k = 0; k < std::size(kForwarded); ++k) sigaction(kForwarded[k], &old_actions[k], nullptr);
  g_child = 0;
  g_temporaries = nullptr;
  pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127 && r.output.empty())
    throw UserError(fmt::format("cannot start {}", python));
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

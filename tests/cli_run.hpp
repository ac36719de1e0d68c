// Running the nlinkrl executable as a user does (stdout and stderr together) from a test.
#pragma once

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <sys/wait.h>

#include <catch2/catch.hpp>

namespace nlinkrl::test {

struct CliResult {
  int code;  // exit code; -1 if the process did not exit normally (a crash)
  std::string out;
};

// `merge_stderr = false` leaves redirections to `args` (e.g. "2>&1 >/dev/full").
// env: assignments put before the command ("NLINKRL_KERNELS=sse2").
inline CliResult run_cli(const std::string& args, bool merge_stderr = true, const std::string& env = "") {
  const std::string cmd = (env.empty() ? "" : env + " ") + std::string(NLINKRL_BINARY) + " " + args + (merge_stderr ? " 2>&1" : "");
  CliResult r{-1, ""};
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// `nlinkrl args` fails as a user error should: exit 2 and one line on stderr, "nlinkrl: error:
// ..." containing `expected`; with `notes`, notes may come before that line (it stays the last).
// Standard output (e.g. lqr's gains, printed before the write fails) is not looked at.
inline void check_one_line_error(const std::string& args, const std::string& expected, bool notes = false) {
  const auto r = run_cli(args + " 2>&1 >/dev/null", false);
  INFO("nlinkrl " << args << "\n" << r.out);
  CHECK(r.code == 2);
  const auto last = r.out.rfind("nlinkrl: error: ");
  REQUIRE(last != std::string::npos);
  CHECK(r.out.find('\n', last) == r.out.size() - 1);  // the error is the last line
  if (!notes) CHECK(count_lines(r.out) == 1);
  if (!notes) CHECK(last == 0);
  CHECK_THAT(r.out, Catch::Contains(expected));
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

}  // namespace nlinkrl::test

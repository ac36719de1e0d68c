#include "nlinkrl/util/read_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

std::string input_problem(const std::string& path, std::uint64_t max_bytes) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::strerror(errno);
  if (S_ISDIR(st.st_mode)) return "it is a directory";
  if (!S_ISREG(st.st_mode)) return "it is not a regular file (a FIFO, device or socket)";
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes)
    return fmt::format("it has {} bytes, over the limit of {} MiB", static_cast<std::uint64_t>(st.st_size),
                       max_bytes >> 20);
  return "";
}

void require_regular_input(const std::string& path, std::uint64_t max_bytes) {
  const std::string why = input_problem(path, max_bytes);
  if (!why.empty()) throw UserError(fmt::format("cannot read '{}': {}", path, why));
}

std::string read_file(const std::string& path, std::uint64_t max_bytes) {
  require_regular_input(path, max_bytes);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw UserError(fmt::format("cannot read '{}': {}", path, std::strerror(errno)));
  std::string out;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw UserError(fmt::format("cannot read '{}': {}", path, std::strerror(err)));
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
    if (out.size() > max_bytes) {  // it grew after the check
      ::close(fd);
      throw UserError(fmt::format("cannot read '{}': over the limit of {} MiB", path, max_bytes >> 20));
    }
  }
  ::close(fd);
  return out;
}

}  // namespace nlinkrl
